"""The names of the C library: what a parameter field or a file of the generated C must not be.

A parameter becomes a struct field (``params->NAME``) and the spec's ``name`` a file
(``NAME.h``, included by the integrator with ``-I DIR``).  A field named like a macro of a header
the C includes (``NULL``, ``NAN``, ``errno``, ``EOF``, ``M_PI`` in GNU mode) or like a macro the
compiler predefines (``linux``, ``unix`` outside strict ISO mode) breaks the build or silently
changes it; a file named like a system header (``features.h``, which ``<stdio.h>`` includes)
shadows it.  So three sets, kept here and nowhere else:

:data:`C99_LIBRARY`
    every identifier the C99 standard headers declare or define (ISO/IEC 9899:1999, Annex B):
    macros, types, functions and objects, the float and long double variants included;
:data:`LIBC_MACROS`
    every macro name (without a leading underscore) the C99 headers define in glibc 2.36 under
    ``-std=c99``, the compilers' default mode and ``-std=gnu11 -D_GNU_SOURCE``, with gcc 12,
    clang 14 and the PowerPC and ARM hard-float cross gcc of ``designer verify --target`` -- the
    POSIX, X/Open and GNU extensions those headers expose (``EINVAL``, ``SIGINT``, ``M_PI``,
    ``PT_R0``); regenerate with ``gcc -dM -E`` over the 24 headers (tests/test_c_hardening.py
    derives it again from the installed compilers and fails on any name missing here);
:data:`PREDEFINED_MACROS`
    the macros the compilers predefine outside the reserved namespace (gcc, clang and the
    PowerPC and ARM cross compilers in GNU mode, and the historic target names gcc defines
    elsewhere: ``sun``, ``vax``, ``mips`` ...);

and :data:`SYSTEM_HEADERS`, the top-level header names of C99/C11/C23, POSIX.1-2008, glibc and
the gcc and clang resource directories (the cross compilers' too): a spec ``name`` must be none of
them (tests/test_c_hardening.py lists the headers a build of the C99 headers opens, and each
compiler's resource directory, and fails on any the loader accepts).
"""

from __future__ import annotations

__all__ = ["C99_LIBRARY", "LIBC_MACROS", "PREDEFINED_MACROS", "SYSTEM_HEADERS", "C_LIBRARY_NAMES", "why_reserved"]


def _words(text: str) -> frozenset:
    return frozenset(text.split())


def _with_variants(names: str) -> set:
    """Each math function with its float and long double variants (sin, sinf, sinl)."""
    return {v for n in names.split() for v in (n, n + "f", n + "l")}


_MATH = """acos asin atan atan2 cos sin tan acosh asinh atanh cosh sinh tanh exp exp2 expm1 frexp ilogb
    ldexp log log10 log1p log2 logb modf scalbn scalbln cbrt fabs hypot pow sqrt erf erfc lgamma tgamma
    ceil floor nearbyint rint lrint llrint round lround llround trunc fmod remainder remquo copysign nan
    nextafter nexttoward fdim fmax fmin fma"""
_COMPLEX = """cacos casin catan ccos csin ctan cacosh casinh catanh ccosh csinh ctanh cexp clog cabs cpow
    csqrt carg cimag conj cproj creal"""
_INT_TYPES = {f"{p}{k}{n}_t" for p in ("int", "uint") for k in ("", "_least", "_fast") for n in (8, 16, 32, 64)}
_INT_LIMITS = {f"{p}{k}{n}_{m}" for p in ("INT", "UINT") for k in ("", "_LEAST", "_FAST") for n in (8, 16, 32, 64)
               for m in ("MIN", "MAX") if not (p == "UINT" and m == "MIN")}
_INT_CONST = {f"{p}{n}_C" for p in ("INT", "UINT") for n in (8, 16, 32, 64)}
_FORMATS = {f"{io}{c}{k}" for io in ("PRI", "SCN") for c in "diouxX" if not (io == "SCN" and c == "X")
            for k in [*(f"{w}{n}" for w in ("", "LEAST", "FAST") for n in (8, 16, 32, 64)), "MAX", "PTR"]}

C99_LIBRARY = frozenset(
    _with_variants(_MATH) | _with_variants(_COMPLEX) | _INT_TYPES | _INT_LIMITS | _INT_CONST | _FORMATS
    | _words("""
    assert NDEBUG
    complex imaginary I _Complex_I _Imaginary_I CX_LIMITED_RANGE
    isalnum isalpha isblank iscntrl isdigit isgraph islower isprint ispunct isspace isupper isxdigit
    tolower toupper
    EDOM EILSEQ ERANGE errno
    fenv_t fexcept_t FE_DIVBYZERO FE_INEXACT FE_INVALID FE_OVERFLOW FE_UNDERFLOW FE_ALL_EXCEPT
    FE_DOWNWARD FE_TONEAREST FE_TOWARDZERO FE_UPWARD FE_DFL_ENV FENV_ACCESS feclearexcept
    fegetexceptflag feraiseexcept fesetexceptflag fetestexcept fegetround fesetround fegetenv
    feholdexcept fesetenv feupdateenv
    FLT_ROUNDS FLT_EVAL_METHOD FLT_RADIX FLT_MANT_DIG DBL_MANT_DIG LDBL_MANT_DIG DECIMAL_DIG FLT_DIG
    DBL_DIG LDBL_DIG FLT_MIN_EXP DBL_MIN_EXP LDBL_MIN_EXP FLT_MIN_10_EXP DBL_MIN_10_EXP LDBL_MIN_10_EXP
    FLT_MAX_EXP DBL_MAX_EXP LDBL_MAX_EXP FLT_MAX_10_EXP DBL_MAX_10_EXP LDBL_MAX_10_EXP FLT_MAX DBL_MAX
    LDBL_MAX FLT_EPSILON DBL_EPSILON LDBL_EPSILON FLT_MIN DBL_MIN LDBL_MIN
    imaxdiv_t imaxabs imaxdiv strtoimax strtoumax wcstoimax wcstoumax
    and and_eq bitand bitor compl not not_eq or or_eq xor xor_eq
    CHAR_BIT SCHAR_MIN SCHAR_MAX UCHAR_MAX CHAR_MIN CHAR_MAX MB_LEN_MAX SHRT_MIN SHRT_MAX USHRT_MAX
    INT_MIN INT_MAX UINT_MAX LONG_MIN LONG_MAX ULONG_MAX LLONG_MIN LLONG_MAX ULLONG_MAX
    lconv LC_ALL LC_COLLATE LC_CTYPE LC_MONETARY LC_NUMERIC LC_TIME NULL setlocale localeconv
    float_t double_t HUGE_VAL HUGE_VALF HUGE_VALL INFINITY NAN FP_INFINITE FP_NAN FP_NORMAL
    FP_SUBNORMAL FP_ZERO FP_FAST_FMA FP_FAST_FMAF FP_FAST_FMAL FP_ILOGB0 FP_ILOGBNAN MATH_ERRNO
    MATH_ERREXCEPT math_errhandling FP_CONTRACT fpclassify isfinite isinf isnan isnormal signbit
    isgreater isgreaterequal isless islessequal islessgreater isunordered
    jmp_buf setjmp longjmp
    sig_atomic_t SIG_DFL SIG_ERR SIG_IGN SIGABRT SIGFPE SIGILL SIGINT SIGSEGV SIGTERM signal raise
    va_list va_arg va_copy va_end va_start
    bool true false __bool_true_false_are_defined
    ptrdiff_t size_t wchar_t offsetof
    intptr_t uintptr_t intmax_t uintmax_t INTPTR_MIN INTPTR_MAX UINTPTR_MAX INTMAX_MIN INTMAX_MAX
    UINTMAX_MAX PTRDIFF_MIN PTRDIFF_MAX SIG_ATOMIC_MIN SIG_ATOMIC_MAX SIZE_MAX WCHAR_MIN WCHAR_MAX
    WINT_MIN WINT_MAX INTMAX_C UINTMAX_C
    FILE fpos_t _IOFBF _IOLBF _IONBF BUFSIZ EOF FOPEN_MAX FILENAME_MAX L_tmpnam SEEK_CUR SEEK_END
    SEEK_SET TMP_MAX stderr stdin stdout remove rename tmpfile tmpnam fclose fflush fopen freopen
    setbuf setvbuf fprintf fscanf printf scanf snprintf sprintf sscanf vfprintf vfscanf vprintf
    vscanf vsnprintf vsprintf vsscanf fgetc fgets fputc fputs getc getchar gets putc putchar puts
    ungetc fread fwrite fgetpos fseek fsetpos ftell rewind clearerr feof ferror perror
    div_t ldiv_t lldiv_t EXIT_FAILURE EXIT_SUCCESS RAND_MAX MB_CUR_MAX atof atoi atol atoll strtod
    strtof strtold strtol strtoll strtoul strtoull rand srand calloc free malloc realloc abort
    atexit exit _Exit getenv system bsearch qsort abs labs llabs div ldiv lldiv mblen mbtowc wctomb
    mbstowcs wcstombs
    memcpy memmove strcpy strncpy strcat strncat memcmp strcmp strcoll strncmp strxfrm memchr strchr
    strcspn strpbrk strrchr strspn strstr strtok memset strerror strlen
    CLOCKS_PER_SEC clock_t time_t tm clock difftime mktime time asctime ctime gmtime localtime
    strftime
    mbstate_t wint_t WEOF fwprintf fwscanf swprintf swscanf vfwprintf vfwscanf vswprintf vswscanf
    vwprintf vwscanf wprintf wscanf fgetwc fgetws fputwc fputws fwide getwc getwchar putwc putwchar
    ungetwc wcstod wcstof wcstold wcstol wcstoll wcstoul wcstoull wcscpy wcsncpy wmemcpy wmemmove
    wcscat wcsncat wcscmp wcscoll wcsncmp wcsxfrm wmemcmp wcschr wcscspn wcspbrk wcsrchr wcsspn
    wcsstr wcstok wmemchr wcslen wmemset wcsftime btowc wctob mbsinit mbrlen mbrtowc wcrtomb
    mbsrtowcs wcsrtombs
    wctrans_t wctype_t iswalnum iswalpha iswblank iswcntrl iswdigit iswgraph iswlower iswprint
    iswpunct iswspace iswupper iswxdigit iswctype wctype towlower towupper towctrans wctrans
    """)
)

LIBC_MACROS = _words("""
    ADJ_ESTERROR ADJ_FREQUENCY ADJ_MAXERROR ADJ_MICRO ADJ_NANO ADJ_OFFSET ADJ_OFFSET_SINGLESHOT
    ADJ_OFFSET_SS_READ ADJ_SETOFFSET ADJ_STATUS ADJ_TAI ADJ_TICK ADJ_TIMECONST AIO_PRIO_DELTA_MAX
    BC_BASE_MAX BC_DIM_MAX BC_SCALE_MAX BC_STRING_MAX BIG_ENDIAN BOOL_MAX BOOL_WIDTH BUFSIZ BUS_ADRALN
    BUS_ADRERR BUS_MCEERR_AO BUS_MCEERR_AR BUS_OBJERR BYTE_ORDER CHARCLASS_NAME_MAX CHAR_BIT CHAR_MAX
    CHAR_MIN CHAR_WIDTH CLD_CONTINUED CLD_DUMPED CLD_EXITED CLD_KILLED CLD_STOPPED CLD_TRAPPED
    CLOCKS_PER_SEC CLOCK_BOOTTIME CLOCK_BOOTTIME_ALARM CLOCK_MONOTONIC CLOCK_MONOTONIC_COARSE
    CLOCK_MONOTONIC_RAW CLOCK_PROCESS_CPUTIME_ID CLOCK_REALTIME CLOCK_REALTIME_ALARM CLOCK_REALTIME_COARSE
    CLOCK_TAI CLOCK_THREAD_CPUTIME_ID CLOSE_RANGE_CLOEXEC CLOSE_RANGE_UNSHARE CMPLX CMPLXF CMPLXF128
    CMPLXF32 CMPLXF32X CMPLXF64 CMPLXF64X CMPLXL COLL_WEIGHTS_MAX DBL_DECIMAL_DIG DBL_DIG DBL_EPSILON
    DBL_HAS_SUBNORM DBL_MANT_DIG DBL_MAX DBL_MAX_10_EXP DBL_MAX_EXP DBL_MIN DBL_MIN_10_EXP DBL_MIN_EXP
    DBL_TRUE_MIN DECIMAL_DIG DELAYTIMER_MAX E2BIG EACCES EADDRINUSE EADDRNOTAVAIL EADV EAFNOSUPPORT EAGAIN
    EALREADY EBADE EBADF EBADFD EBADMSG EBADR EBADRQC EBADSLT EBFONT EBUSY ECANCELED ECHILD ECHRNG ECOMM
    ECONNABORTED ECONNREFUSED ECONNRESET EDEADLK EDEADLOCK EDESTADDRREQ EDOM EDOTDOT EDQUOT EEXIST EFAULT
    EFBIG EHOSTDOWN EHOSTUNREACH EHWPOISON EIDRM EILSEQ EINPROGRESS EINTR EINVAL EIO EISCONN EISDIR EISNAM
    EKEYEXPIRED EKEYREJECTED EKEYREVOKED EL2HLT EL2NSYNC EL3HLT EL3RST ELIBACC ELIBBAD ELIBEXEC ELIBMAX
    ELIBSCN ELNRNG ELOOP EMEDIUMTYPE EMFILE EMLINK EMSGSIZE EMULTIHOP ENAMETOOLONG ENAVAIL ENETDOWN
    ENETRESET ENETUNREACH ENFILE ENOANO ENOBUFS ENOCSI ENODATA ENODEV ENOENT ENOEXEC ENOKEY ENOLCK ENOLINK
    ENOMEDIUM ENOMEM ENOMSG ENONET ENOPKG ENOPROTOOPT ENOSPC ENOSR ENOSTR ENOSYS ENOTBLK ENOTCONN ENOTDIR
    ENOTEMPTY ENOTNAM ENOTRECOVERABLE ENOTSOCK ENOTSUP ENOTTY ENOTUNIQ ENXIO EOF EOPNOTSUPP EOVERFLOW
    EOWNERDEAD EPERM EPFNOSUPPORT EPIPE EPROTO EPROTONOSUPPORT EPROTOTYPE ERANGE EREMCHG EREMOTE EREMOTEIO
    ERESTART ERFKILL EROFS ESHUTDOWN ESOCKTNOSUPPORT ESPIPE ESRCH ESRMNT ESTALE ESTRPIPE ETIME ETIMEDOUT
    ETOOMANYREFS ETXTBSY EUCLEAN EUNATCH EUSERS EWOULDBLOCK EXDEV EXFULL EXIT_FAILURE EXIT_SUCCESS
    EXPR_NEST_MAX FD_CLR FD_ISSET FD_SET FD_SETSIZE FD_ZERO FE_ALL_EXCEPT FE_DFL_ENV FE_DFL_MODE
    FE_DIVBYZERO FE_DOWNWARD FE_INEXACT FE_INVALID FE_NOMASK_ENV FE_OVERFLOW FE_TONEAREST FE_TOWARDZERO
    FE_UNDERFLOW FE_UPWARD FILENAME_MAX FLT_DECIMAL_DIG FLT_DIG FLT_EPSILON FLT_EVAL_METHOD FLT_HAS_SUBNORM
    FLT_MANT_DIG FLT_MAX FLT_MAX_10_EXP FLT_MAX_EXP FLT_MIN FLT_MIN_10_EXP FLT_MIN_EXP FLT_RADIX FLT_ROUNDS
    FLT_TRUE_MIN FOPEN_MAX FPE_CONDTRAP FPE_FLTDIV FPE_FLTINV FPE_FLTOVF FPE_FLTRES FPE_FLTSUB FPE_FLTUND
    FPE_FLTUNK FPE_INTDIV FPE_INTOVF FP_ILOGB0 FP_ILOGBNAN FP_INFINITE FP_INT_DOWNWARD FP_INT_TONEAREST
    FP_INT_TONEARESTFROMZERO FP_INT_TOWARDZERO FP_INT_UPWARD FP_LLOGB0 FP_LLOGBNAN FP_NAN FP_NORMAL
    FP_SUBNORMAL FP_XSTATE_MAGIC1 FP_XSTATE_MAGIC2 FP_XSTATE_MAGIC2_SIZE FP_ZERO F_LOCK F_OK F_TEST F_TLOCK
    F_ULOCK HOST_NAME_MAX HUGE_VAL HUGE_VALF HUGE_VALL HUGE_VAL_F128 HUGE_VAL_F32 HUGE_VAL_F32X HUGE_VAL_F64
    HUGE_VAL_F64X I ILL_BADIADDR ILL_BADSTK ILL_COPROC ILL_ILLADR ILL_ILLOPC ILL_ILLOPN ILL_ILLTRP
    ILL_PRVOPC ILL_PRVREG INFINITY INT16_C INT16_MAX INT16_MIN INT16_WIDTH INT32_C INT32_MAX INT32_MIN
    INT32_WIDTH INT64_C INT64_MAX INT64_MIN INT64_WIDTH INT8_C INT8_MAX INT8_MIN INT8_WIDTH INTMAX_C
    INTMAX_MAX INTMAX_MIN INTMAX_WIDTH INTPTR_MAX INTPTR_MIN INTPTR_WIDTH INT_FAST16_MAX INT_FAST16_MIN
    INT_FAST16_WIDTH INT_FAST32_MAX INT_FAST32_MIN INT_FAST32_WIDTH INT_FAST64_MAX INT_FAST64_MIN
    INT_FAST64_WIDTH INT_FAST8_MAX INT_FAST8_MIN INT_FAST8_WIDTH INT_LEAST16_MAX INT_LEAST16_MIN
    INT_LEAST16_WIDTH INT_LEAST32_MAX INT_LEAST32_MIN INT_LEAST32_WIDTH INT_LEAST64_MAX INT_LEAST64_MIN
    INT_LEAST64_WIDTH INT_LEAST8_MAX INT_LEAST8_MIN INT_LEAST8_WIDTH INT_MAX INT_MIN INT_WIDTH IOV_MAX
    LC_ADDRESS LC_ADDRESS_MASK LC_ALL LC_ALL_MASK LC_COLLATE LC_COLLATE_MASK LC_CTYPE LC_CTYPE_MASK
    LC_GLOBAL_LOCALE LC_IDENTIFICATION LC_IDENTIFICATION_MASK LC_MEASUREMENT LC_MEASUREMENT_MASK LC_MESSAGES
    LC_MESSAGES_MASK LC_MONETARY LC_MONETARY_MASK LC_NAME LC_NAME_MASK LC_NUMERIC LC_NUMERIC_MASK LC_PAPER
    LC_PAPER_MASK LC_TELEPHONE LC_TELEPHONE_MASK LC_TIME LC_TIME_MASK LDBL_DECIMAL_DIG LDBL_DIG LDBL_EPSILON
    LDBL_HAS_SUBNORM LDBL_MANT_DIG LDBL_MAX LDBL_MAX_10_EXP LDBL_MAX_EXP LDBL_MIN LDBL_MIN_10_EXP
    LDBL_MIN_EXP LDBL_TRUE_MIN LINE_MAX LITTLE_ENDIAN LLONG_MAX LLONG_MIN LLONG_WIDTH LOGIN_NAME_MAX
    LONG_BIT LONG_LONG_MAX LONG_LONG_MIN LONG_MAX LONG_MIN LONG_WIDTH L_INCR L_SET L_XTND L_ctermid
    L_cuserid L_tmpnam MATH_ERREXCEPT MATH_ERRNO MAXFLOAT MAX_CANON MAX_INPUT MB_CUR_MAX MB_LEN_MAX
    MINSIGSTKSZ MOD_CLKA MOD_CLKB MOD_ESTERROR MOD_FREQUENCY MOD_MAXERROR MOD_MICRO MOD_NANO MOD_OFFSET
    MOD_STATUS MOD_TAI MOD_TIMECONST MQ_PRIO_MAX M_1_PI M_1_PIf M_1_PIf128 M_1_PIf32 M_1_PIf32x M_1_PIf64
    M_1_PIf64x M_1_PIl M_2_PI M_2_PIf M_2_PIf128 M_2_PIf32 M_2_PIf32x M_2_PIf64 M_2_PIf64x M_2_PIl
    M_2_SQRTPI M_2_SQRTPIf M_2_SQRTPIf128 M_2_SQRTPIf32 M_2_SQRTPIf32x M_2_SQRTPIf64 M_2_SQRTPIf64x
    M_2_SQRTPIl M_E M_Ef M_Ef128 M_Ef32 M_Ef32x M_Ef64 M_Ef64x M_El M_LN10 M_LN10f M_LN10f128 M_LN10f32
    M_LN10f32x M_LN10f64 M_LN10f64x M_LN10l M_LN2 M_LN2f M_LN2f128 M_LN2f32 M_LN2f32x M_LN2f64 M_LN2f64x
    M_LN2l M_LOG10E M_LOG10Ef M_LOG10Ef128 M_LOG10Ef32 M_LOG10Ef32x M_LOG10Ef64 M_LOG10Ef64x M_LOG10El
    M_LOG2E M_LOG2Ef M_LOG2Ef128 M_LOG2Ef32 M_LOG2Ef32x M_LOG2Ef64 M_LOG2Ef64x M_LOG2El M_PI M_PI_2 M_PI_2f
    M_PI_2f128 M_PI_2f32 M_PI_2f32x M_PI_2f64 M_PI_2f64x M_PI_2l M_PI_4 M_PI_4f M_PI_4f128 M_PI_4f32
    M_PI_4f32x M_PI_4f64 M_PI_4f64x M_PI_4l M_PIf M_PIf128 M_PIf32 M_PIf32x M_PIf64 M_PIf64x M_PIl M_SQRT1_2
    M_SQRT1_2f M_SQRT1_2f128 M_SQRT1_2f32 M_SQRT1_2f32x M_SQRT1_2f64 M_SQRT1_2f64x M_SQRT1_2l M_SQRT2
    M_SQRT2f M_SQRT2f128 M_SQRT2f32 M_SQRT2f32x M_SQRT2f64 M_SQRT2f64x M_SQRT2l NAME_MAX NAN NFDBITS NGREG
    NGROUPS_MAX NL_ARGMAX NL_LANGMAX NL_MSGMAX NL_NMAX NL_SETMAX NL_TEXTMAX NSIG NULL NZERO PATH_MAX
    PDP_ENDIAN PIPE_BUF POLL_ERR POLL_HUP POLL_IN POLL_MSG POLL_OUT POLL_PRI PRIX16 PRIX32 PRIX64 PRIX8
    PRIXFAST16 PRIXFAST32 PRIXFAST64 PRIXFAST8 PRIXLEAST16 PRIXLEAST32 PRIXLEAST64 PRIXLEAST8 PRIXMAX
    PRIXPTR PRId16 PRId32 PRId64 PRId8 PRIdFAST16 PRIdFAST32 PRIdFAST64 PRIdFAST8 PRIdLEAST16 PRIdLEAST32
    PRIdLEAST64 PRIdLEAST8 PRIdMAX PRIdPTR PRIi16 PRIi32 PRIi64 PRIi8 PRIiFAST16 PRIiFAST32 PRIiFAST64
    PRIiFAST8 PRIiLEAST16 PRIiLEAST32 PRIiLEAST64 PRIiLEAST8 PRIiMAX PRIiPTR PRIo16 PRIo32 PRIo64 PRIo8
    PRIoFAST16 PRIoFAST32 PRIoFAST64 PRIoFAST8 PRIoLEAST16 PRIoLEAST32 PRIoLEAST64 PRIoLEAST8 PRIoMAX
    PRIoPTR PRIu16 PRIu32 PRIu64 PRIu8 PRIuFAST16 PRIuFAST32 PRIuFAST64 PRIuFAST8 PRIuLEAST16 PRIuLEAST32
    PRIuLEAST64 PRIuLEAST8 PRIuMAX PRIuPTR PRIx16 PRIx32 PRIx64 PRIx8 PRIxFAST16 PRIxFAST32 PRIxFAST64
    PRIxFAST8 PRIxLEAST16 PRIxLEAST32 PRIxLEAST64 PRIxLEAST8 PRIxMAX PRIxPTR PTHREAD_DESTRUCTOR_ITERATIONS
    PTHREAD_KEYS_MAX PTHREAD_STACK_MIN PTRDIFF_MAX PTRDIFF_MIN PTRDIFF_WIDTH P_tmpdir RAND_MAX REG_CR2
    REG_CSGSFS REG_EFL REG_ERR REG_OLDMASK REG_R10 REG_R11 REG_R12 REG_R13 REG_R14 REG_R15 REG_R8 REG_R9
    REG_RAX REG_RBP REG_RBX REG_RCX REG_RDI REG_RDX REG_RIP REG_RSI REG_RSP REG_TRAPNO RENAME_EXCHANGE
    RENAME_NOREPLACE RENAME_WHITEOUT RE_DUP_MAX RTSIG_MAX R_OK SA_INTERRUPT SA_NOCLDSTOP SA_NOCLDWAIT
    SA_NODEFER SA_NOMASK SA_ONESHOT SA_ONSTACK SA_RESETHAND SA_RESTART SA_SIGINFO SA_STACK SCHAR_MAX
    SCHAR_MIN SCHAR_WIDTH SCNd16 SCNd32 SCNd64 SCNd8 SCNdFAST16 SCNdFAST32 SCNdFAST64 SCNdFAST8 SCNdLEAST16
    SCNdLEAST32 SCNdLEAST64 SCNdLEAST8 SCNdMAX SCNdPTR SCNi16 SCNi32 SCNi64 SCNi8 SCNiFAST16 SCNiFAST32
    SCNiFAST64 SCNiFAST8 SCNiLEAST16 SCNiLEAST32 SCNiLEAST64 SCNiLEAST8 SCNiMAX SCNiPTR SCNo16 SCNo32 SCNo64
    SCNo8 SCNoFAST16 SCNoFAST32 SCNoFAST64 SCNoFAST8 SCNoLEAST16 SCNoLEAST32 SCNoLEAST64 SCNoLEAST8 SCNoMAX
    SCNoPTR SCNu16 SCNu32 SCNu64 SCNu8 SCNuFAST16 SCNuFAST32 SCNuFAST64 SCNuFAST8 SCNuLEAST16 SCNuLEAST32
    SCNuLEAST64 SCNuLEAST8 SCNuMAX SCNuPTR SCNx16 SCNx32 SCNx64 SCNx8 SCNxFAST16 SCNxFAST32 SCNxFAST64
    SCNxFAST8 SCNxLEAST16 SCNxLEAST32 SCNxLEAST64 SCNxLEAST8 SCNxMAX SCNxPTR SEEK_CUR SEEK_DATA SEEK_END
    SEEK_HOLE SEEK_SET SEGV_ACCADI SEGV_ACCERR SEGV_ADIDERR SEGV_ADIPERR SEGV_BNDERR SEGV_MAPERR
    SEGV_MTEAERR SEGV_MTESERR SEGV_PKUERR SEM_VALUE_MAX SHRT_MAX SHRT_MIN SHRT_WIDTH SIGABRT SIGALRM SIGBUS
    SIGCHLD SIGCLD SIGCONT SIGEV_NONE SIGEV_SIGNAL SIGEV_THREAD SIGEV_THREAD_ID SIGFPE SIGHUP SIGILL SIGINT
    SIGIO SIGIOT SIGKILL SIGPIPE SIGPOLL SIGPROF SIGPWR SIGQUIT SIGRTMAX SIGRTMIN SIGSEGV SIGSTKFLT SIGSTKSZ
    SIGSTOP SIGSYS SIGTERM SIGTRAP SIGTSTP SIGTTIN SIGTTOU SIGURG SIGUSR1 SIGUSR2 SIGVTALRM SIGWINCH SIGXCPU
    SIGXFSZ SIG_ATOMIC_MAX SIG_ATOMIC_MIN SIG_ATOMIC_WIDTH SIG_BLOCK SIG_DFL SIG_ERR SIG_HOLD SIG_IGN
    SIG_SETMASK SIG_UNBLOCK SIZE_MAX SIZE_WIDTH SI_ASYNCIO SI_ASYNCNL SI_DETHREAD SI_KERNEL SI_MESGQ
    SI_QUEUE SI_SIGIO SI_TIMER SI_TKILL SI_USER SNAN SNANF SNANF128 SNANF32 SNANF32X SNANF64 SNANF64X SNANL
    SSIZE_MAX SS_DISABLE SS_ONSTACK STA_CLK STA_CLOCKERR STA_DEL STA_FLL STA_FREQHOLD STA_INS STA_MODE
    STA_NANO STA_PLL STA_PPSERROR STA_PPSFREQ STA_PPSJITTER STA_PPSSIGNAL STA_PPSTIME STA_PPSWANDER
    STA_RONLY STA_UNSYNC STDERR_FILENO STDIN_FILENO STDOUT_FILENO TEMP_FAILURE_RETRY TIMER_ABSTIME TIME_UTC
    TMP_MAX TRAP_BRANCH TRAP_BRKPT TRAP_HWBKPT TRAP_TRACE TRAP_UNK TTY_NAME_MAX UCHAR_MAX UCHAR_WIDTH
    UINT16_C UINT16_MAX UINT16_WIDTH UINT32_C UINT32_MAX UINT32_WIDTH UINT64_C UINT64_MAX UINT64_WIDTH
    UINT8_C UINT8_MAX UINT8_WIDTH UINTMAX_C UINTMAX_MAX UINTMAX_WIDTH UINTPTR_MAX UINTPTR_WIDTH
    UINT_FAST16_MAX UINT_FAST16_WIDTH UINT_FAST32_MAX UINT_FAST32_WIDTH UINT_FAST64_MAX UINT_FAST64_WIDTH
    UINT_FAST8_MAX UINT_FAST8_WIDTH UINT_LEAST16_MAX UINT_LEAST16_WIDTH UINT_LEAST32_MAX UINT_LEAST32_WIDTH
    UINT_LEAST64_MAX UINT_LEAST64_WIDTH UINT_LEAST8_MAX UINT_LEAST8_WIDTH UINT_MAX UINT_WIDTH ULLONG_MAX
    ULLONG_WIDTH ULONG_LONG_MAX ULONG_MAX ULONG_WIDTH USHRT_MAX USHRT_WIDTH WCHAR_MAX WCHAR_MIN WCHAR_WIDTH
    WCONTINUED WEOF WEXITED WEXITSTATUS WIFCONTINUED WIFEXITED WIFSIGNALED WIFSTOPPED WINT_MAX WINT_MIN
    WINT_WIDTH WNOHANG WNOWAIT WORD_BIT WSTOPPED WSTOPSIG WTERMSIG WUNTRACED W_OK XATTR_LIST_MAX
    XATTR_NAME_MAX XATTR_SIZE_MAX X_OK acos acosh alloca and and_eq asin asinh assert assert_perror atan
    atan2 atanh be16toh be32toh be64toh bitand bitor bool carg cbrt ceil cimag compl complex conj copysign
    cos cosh cproj creal dadd ddiv dfma dmul dsqrt dsub erf erfc errno exp exp10 exp2 expm1 f32add f32div
    f32fma f32mul f32sqrt f32sub f32xadd f32xdiv f32xfma f32xmul f32xsqrt f32xsub f64add f64div f64fma
    f64mul f64sqrt f64sub f64xadd f64xdiv f64xfma f64xmul f64xsqrt f64xsub fabs fadd false fdim fdiv ffma
    floor fma fmax fmaximum fmaximum_mag fmaximum_mag_num fmaximum_num fmaxmag fmin fminimum fminimum_mag
    fminimum_mag_num fminimum_num fminmag fmod fmul fpclassify frexp fromfp fromfpx fsqrt fsub htobe16
    htobe32 htobe64 htole16 htole32 htole64 hypot ilogb isalnum isalnum_l isalpha isalpha_l isascii
    isascii_l isblank isblank_l iscanonical iscntrl iscntrl_l isdigit isdigit_l iseqsig isfinite isgraph
    isgraph_l isgreater isgreaterequal isinf isless islessequal islessgreater islower islower_l isnan
    isnormal isprint isprint_l ispunct ispunct_l issignaling isspace isspace_l issubnormal isunordered
    isupper isupper_l isxdigit isxdigit_l iszero ldexp le16toh le32toh le64toh lgamma linux llogb llrint
    llround log log10 log1p log2 logb lrint lround math_errhandling nearbyint nextafter nextdown nexttoward
    nextup not not_eq offsetof or or_eq pow remainder remquo rint round roundeven sa_handler sa_sigaction
    scalb scalbln scalbn setjmp si_addr si_addr_lsb si_arch si_band si_call_addr si_fd si_int si_lower
    si_overrun si_pid si_pkey si_ptr si_status si_stime si_syscall si_timerid si_uid si_upper si_utime
    si_value sigev_notify_attributes sigev_notify_function sigmask signbit sigsetjmp sin sinh sqrt
    static_assert stderr stdin stdout strdupa strndupa tan tanh tgamma toascii toascii_l true trunc ufromfp
    ufromfpx unix va_arg va_copy va_end va_start xor xor_eq
""") | _words(  # the 32-bit targets of designer verify: PowerPC and ARM hard-float glibc
    """
    FE_ALL_INVALID FE_ENABLED_ENV FE_EXCEPT_SHIFT FE_INVALID_COMPARE FE_INVALID_IDI FE_INVALID_IMZ
    FE_INVALID_INTEGER_CONVERSION FE_INVALID_ISI FE_INVALID_SNAN FE_INVALID_SOFTWARE FE_INVALID_SQRT
    FE_INVALID_ZDZ FE_MASK_ENV FE_NONIEEE_ENV PPC_BREAKPOINT_CONDITION_AND
    PPC_BREAKPOINT_CONDITION_AND_OR PPC_BREAKPOINT_CONDITION_BE PPC_BREAKPOINT_CONDITION_BE_ALL
    PPC_BREAKPOINT_CONDITION_BE_SHIFT PPC_BREAKPOINT_CONDITION_EXACT PPC_BREAKPOINT_CONDITION_MODE
    PPC_BREAKPOINT_CONDITION_NONE PPC_BREAKPOINT_CONDITION_OR PPC_BREAKPOINT_MODE_EXACT
    PPC_BREAKPOINT_MODE_MASK PPC_BREAKPOINT_MODE_RANGE_EXCLUSIVE PPC_BREAKPOINT_MODE_RANGE_INCLUSIVE
    PPC_BREAKPOINT_TRIGGER_EXECUTE PPC_BREAKPOINT_TRIGGER_READ PPC_BREAKPOINT_TRIGGER_RW
    PPC_BREAKPOINT_TRIGGER_WRITE PPC_DEBUG_FEATURE_DATA_BP_ARCH_31 PPC_DEBUG_FEATURE_DATA_BP_DAWR
    PPC_DEBUG_FEATURE_DATA_BP_MASK PPC_DEBUG_FEATURE_DATA_BP_RANGE PPC_DEBUG_FEATURE_INSN_BP_MASK
    PPC_DEBUG_FEATURE_INSN_BP_RANGE PPC_PTRACE_DELHWDEBUG PPC_PTRACE_GETHWDBGINFO
    PPC_PTRACE_PEEKDATA_3264 PPC_PTRACE_PEEKTEXT_3264 PPC_PTRACE_PEEKUSR_3264 PPC_PTRACE_POKEDATA_3264
    PPC_PTRACE_POKETEXT_3264 PPC_PTRACE_POKEUSR_3264 PPC_PTRACE_SETHWDEBUG PTRACE_GETEVRREGS
    PTRACE_GETFPREGS PTRACE_GETREGS PTRACE_GETREGS64 PTRACE_GETVRREGS PTRACE_GETVSRREGS
    PTRACE_GET_DEBUGREG PTRACE_SETEVRREGS PTRACE_SETFPREGS PTRACE_SETREGS PTRACE_SETREGS64
    PTRACE_SETVRREGS PTRACE_SETVSRREGS PTRACE_SET_DEBUGREG PTRACE_SINGLEBLOCK PTRACE_SYSEMU
    PTRACE_SYSEMU_SINGLESTEP PT_CCR PT_CTR PT_DAR PT_DSCR PT_DSISR PT_FPR0 PT_FPR31 PT_FPSCR PT_LNK
    PT_MQ PT_MSR PT_NIP PT_ORIG_R3 PT_R0 PT_R1 PT_R10 PT_R11 PT_R12 PT_R13 PT_R14 PT_R15 PT_R16 PT_R17
    PT_R18 PT_R19 PT_R2 PT_R20 PT_R21 PT_R22 PT_R23 PT_R24 PT_R25 PT_R26 PT_R27 PT_R28 PT_R29 PT_R3
    PT_R30 PT_R31 PT_R4 PT_R5 PT_R6 PT_R7 PT_R8 PT_R9 PT_REGS_COUNT PT_RESULT PT_TRAP PT_XER REG_R0
    REG_R1 REG_R2 REG_R3 REG_R4 REG_R5 REG_R6 REG_R7 sigcontext_struct
""")

PREDEFINED_MACROS = _words("""
    linux unix i386 i486 i586 i686 PPC powerpc powerpc64 ppc ppc64 pixel vector bool
    sun sparc sparclite mips mipsel mips64 MIPSEB MIPSEL R3000 R4000 vax vms m68k mc68000 mc68010
    mc68020 hppa hp9000 hp800 hp9k8 hpux ibm032 ibm370 ns16000 ns32000 pyr sequent sgi sinix u370
    u3b u3b2 u3b20 u3b200 u3b20d u3b5 ultrix osf alpha nec_ews pdp11 tahoe interix BSD arm thumb
    gnu_linux cygwin
""")

SYSTEM_HEADERS = _words("""
    acc_prof adxintrin aio aliases alloca altivec ammintrin amo amxbf16intrin amxint8intrin amxintrin
    amxtileintrin ar argp argz arm64intr arm_acle arm_bf16 arm_cde arm_cmse arm_fp16 arm_mve
    arm_mve_types arm_neon arm_sve armintr assert avx2intrin avx5124fmapsintrin avx5124vnniwintrin
    avx512bf16intrin avx512bf16vlintrin avx512bitalgintrin avx512bwintrin avx512cdintrin avx512dqintrin
    avx512erintrin avx512fintrin avx512fp16intrin avx512fp16vlintrin avx512ifmaintrin avx512ifmavlintrin
    avx512pfintrin avx512vbmi2intrin avx512vbmi2vlintrin avx512vbmiintrin avx512vbmivlintrin
    avx512vlbf16intrin avx512vlbitalgintrin avx512vlbwintrin avx512vlcdintrin avx512vldqintrin
    avx512vlfp16intrin avx512vlintrin avx512vlvbmi2intrin avx512vlvnniintrin avx512vlvp2intersectintrin
    avx512vnniintrin avx512vnnivlintrin avx512vp2intersectintrin avx512vp2intersectvlintrin
    avx512vpopcntdqintrin avx512vpopcntdqvlintrin avxintrin avxvnniintrin backtrace bmi2intrin bmiintrin
    bmmintrin builtins byteswap cet cetintrin cldemoteintrin clflushoptintrin clwbintrin clzerointrin
    complex cpio cpuid crc32intrin crypt ctype dirent dlfcn elf emmintrin endian enqcmdintrin envz err
    errno error execinfo f16cintrin fcntl features fenv float fma4intrin fmaintrin fmtmsg fnmatch
    fpu_control fstab fts ftw fxsrintrin gconv gcov getopt gfniintrin glob grp gshadow
    hexagon_circ_brev_intrinsics hexagon_protos hexagon_types hresetintrin htmintrin htmxlintrin
    hvx_hexagon_protos ia32intrin iconv ieee754 ifaddrs immintrin intrin inttypes invpcidintrin iso646
    keylockerintrin langinfo lastlog libgen libintl limits link locale lwpintrin lzcntintrin malloc math
    mcheck memory mm3dnow mm_malloc mmintrin mntent monetary movdirintrin mqueue msa mwaitintrin
    mwaitxintrin ndbm netdb nl_types nmmintrin nss obstack omp openacc paths pconfigintrin pkuintrin
    pmmintrin poll popcntintrin ppu_intrinsics prfchwintrin printf proc_service pthread ptwriteintrin
    pty pwd quadmath quadmath_weak rdseedintrin re_comp regex regexp resolv riscv_vector rtmintrin
    s390intrin sched search semaphore serializeintrin setjmp sgtty sgxintrin shadow shaintrin si2vmx
    signal smmintrin spawn spu2vmx stab stdalign stdarg stdatomic stdbit stdbool stdckdint stddef stdfix
    stdint stdio stdio_ext stdlib stdnoreturn string strings stropts syscall sysexits syslimits syslog
    tar tbmintrin termio termios tgmath thread_db threads time tmmintrin trace tsxldtrkintrin ttyent
    uchar ucontext uintrintrin ulimit unistd unwind utime utmp utmpx vadefs vaesintrin values varargs
    vec_types vecintrin vpclmulqdqintrin wait waitpkgintrin wasm_simd128 wbnoinvdintrin wchar wctype
    wmmintrin wordexp x86gprintrin x86intrin xmmintrin xopintrin xsavecintrin xsaveintrin xsaveoptintrin
    xsavesintrin xtestintrin
""")

#: every identifier a parameter of a generated controller must not be
C_LIBRARY_NAMES = C99_LIBRARY | LIBC_MACROS | PREDEFINED_MACROS


def why_reserved(name: str) -> str | None:
    """Why ``name`` is taken by the C library or the compilers (None: it is free)."""
    if name in C99_LIBRARY:
        return "an identifier of the C99 standard headers"
    if name in LIBC_MACROS:
        return "a macro of the C library's headers (POSIX/GNU)"
    if name in PREDEFINED_MACROS:
        return "a macro the C compilers predefine"
    return None
