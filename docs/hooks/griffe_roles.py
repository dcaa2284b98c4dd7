"""A griffe extension for the API page: the docstrings' Sphinx roles as cross-references.

The package's docstrings are numpydoc with Sphinx roles (``:func:`load```, ``:class:`~x.Y```),
which mkdocstrings renders as literal text.  This extension rewrites each role, before rendering,
into an mkdocs-autorefs reference to the object it names -- resolved in the docstring's own scope
(a method's sibling, the module's import) -- when the API page documents that object, and into
plain code otherwise (a link to a page that does not exist would fail ``mkdocs build --strict``).
The documented objects are the ``::: identifier`` blocks of docs/api.md: one list, the page's own.
"""

from __future__ import annotations

import logging
import re
from pathlib import Path

import griffe

#: under mkdocs' logger: ``mkdocs build --strict`` fails on its warnings
LOG = logging.getLogger("mkdocs.plugins.griffe_roles")
#: a role this extension could not rewrite (an unusual spelling) -- rendered, it would be raw text
LEFTOVER = re.compile(r":(?:py:)?[a-z]+:`")

ROLE = re.compile(r":(?:py:)?(?:func|meth|class|mod|attr|data|obj|exc|const):`(~?)([^`<>]+?)`")
_BLOCK = re.compile(r"^::: +(\S+)", re.M)
API_PAGE = Path(__file__).resolve().parent.parent / "api.md"


def documented() -> list[str]:
    """The identifiers the API page renders (its ``:::`` blocks)."""
    return _BLOCK.findall(API_PAGE.read_text(encoding="utf-8"))


class SphinxRoles(griffe.Extension):
    """Rewrite Sphinx roles in every docstring (module docstring)."""

    def __init__(self) -> None:
        super().__init__()
        self.roots = documented()

    def on_object(self, *, obj, loader, **kwargs) -> None:
        """Once the whole package is loaded (names resolve), rewrite ``obj``'s docstring."""
        if obj.docstring is not None and ":" in obj.docstring.value:
            obj.docstring.value = ROLE.sub(lambda m: self._reference(m, obj, loader), obj.docstring.value)
            left = LEFTOVER.search(obj.docstring.value)
            if left is not None:
                LOG.warning("%s: a Sphinx role the API page cannot render: %r", obj.path,
                            obj.docstring.value[left.start():left.start() + 40])

    def on_package(self, *, pkg, loader, **kwargs) -> None:
        """The package's own docstring (``on_object`` is not called for the root)."""
        self.on_object(obj=pkg, loader=loader)

    def _reference(self, match, obj, loader) -> str:
        tilde, target = match.groups()
        shown = target.rsplit(".", 1)[-1] if tilde else target
        path = self._resolve(target, obj, loader)
        return f"[`{shown}`][{path}]" if path is not None else f"`{shown}`"

    def _resolve(self, target: str, obj, loader) -> str | None:
        """The documented object ``target`` names from ``obj``'s scope, or None."""
        first, _, rest = target.partition(".")
        candidates = [target]
        scope = obj
        while scope is not None:  # the name as the docstring's object, its class, its module see it
            try:
                base = scope.resolve(first)
            except Exception:  # noqa: BLE001 -- griffe's NameResolutionError and kin: not in this scope
                base = None
            if base is not None:
                candidates.append(base + ("." + rest if rest else ""))
            if first in getattr(scope, "members", {}):
                candidates.append(scope.path + "." + target)
            scope = scope.parent
        for path in candidates:
            for root in self.roots:
                alias = self._alias(path, root, loader)
                if alias is not None:
                    return alias
        return None

    @staticmethod
    def _alias(path: str, root: str, loader) -> str | None:
        """``path`` as the page documents it under ``root`` (the same object under the name the
        page uses, e.g. designer.api.design.Design -> designer.api.Design), or None."""
        try:
            documented_obj = loader.modules_collection.get_member(root)
            target_obj = loader.modules_collection.get_member(path)
            target_path = getattr(target_obj, "final_target", target_obj).path
            root_path = getattr(documented_obj, "final_target", documented_obj).path
        except Exception:  # noqa: BLE001 -- not found, or an alias of something outside the package
            return None
        if target_path == root_path:
            return root
        # a documented module renders only what its block lists; a class, its documented members
        if (getattr(documented_obj, "is_class", False) and target_path.startswith(root_path + ".")
                and getattr(target_obj, "docstring", None) is not None):
            return root + target_path[len(root_path):]
        return None
