"""No pipeline knowledge: typed TOML tables, staged file writes, the C compiler, progress."""
