"""Error hierarchy of pyetc.

Every error pyetc raises on purpose derives from :class:`PyetcError`; each
subclass also derives from the builtin a caller would naturally catch
(``ValueError`` for bad input, ``OSError`` for files, ``RuntimeError`` for
engines and solvers), so ``except ValueError`` keeps working for callers who
do not know pyetc's classes.  The CLI turns any :class:`PyetcError` into one
line on stderr and a non-zero exit code.
"""


class PyetcError(Exception):
    """Base class of all errors raised by pyetc."""

    #: exit code the command-line interface uses for this error class
    exit_code = 1


class ConfigError(PyetcError, ValueError):
    """A scene, sweep config or option is invalid.

    The message names the file, the field (as a dotted path) and the value.
    """

    exit_code = 2

    def __init__(self, message, *, source=None, field=None, value=None):
        self.message = message
        self.source = source
        self.field = field
        self.value = value
        parts = []
        if source:
            parts.append(str(source))
        if field:
            parts.append(f"field '{field}'")
        prefix = ": ".join(parts)
        text = f"{prefix}: {message}" if prefix else message
        if value is not None:
            text += f" (got {_plain(value)!r})"
        super().__init__(text)


def _plain(value):
    """``value`` with numpy scalars and arrays as Python numbers and lists, so that a
    message quotes ``-0.0001``, not ``np.float64(-0.0001)``."""
    if hasattr(value, "tolist") and hasattr(value, "ndim"):
        return value.tolist()
    if isinstance(value, (list, tuple)):
        return type(value)(_plain(v) for v in value)
    return value


def one_line(exc):
    """An exception's message on one line (PyYAML and h5py messages span several)."""
    return " ".join(str(exc).split())


def with_source(exc, source):
    """``exc`` naming ``source`` (a file) if it names none yet; other errors unchanged.

    ConfigError gets ``source``; PackingError, SolverError, FitError and ModelError get
    it as a prefix of their message.

    For commands that read one file and call functions that do not know its name.
    """
    if isinstance(exc, ConfigError) and not exc.source:
        return type(exc)(exc.message, source=source, field=exc.field, value=exc.value)
    if isinstance(exc, (PackingError, SolverError, FitError, ModelError)) and \
            not str(exc).startswith(str(source)):
        # same class, so the exit code is kept
        return type(exc)(f"{source}: {exc}")
    return exc


class SceneError(ConfigError):
    """A scene description is invalid."""


class PackingError(PyetcError, ValueError):
    """A packing (particles, contacts, box) is inconsistent or unphysical."""

    exit_code = 3


class DumpFormatError(PyetcError, ValueError):
    """An engine dump or particle table cannot be parsed (truncated, missing columns)."""

    exit_code = 3

    def __init__(self, message, *, path=None):
        self.path = path
        super().__init__(f"{path}: {message}" if path else message)


class PyetcFileError(PyetcError, OSError):
    """A file is missing, unreadable, or not a pyetc file."""

    exit_code = 4


class EngineError(PyetcError, RuntimeError):
    """A DEM engine run failed; the message names the cause and the log file."""

    exit_code = 5

    def __init__(self, message, *, log=None, engine=None):
        self.log = log
        self.engine = engine
        text = f"{engine}: {message}" if engine else message
        if log:
            text += f" (see log: {log})"
        super().__init__(text)


class EngineNotFoundError(EngineError):
    """The engine executable is not installed."""


class EngineTimeoutError(EngineError):
    """The engine ran longer than the allowed wall time."""


class NoEquilibriumError(EngineError):
    """The engine finished but the packing missed the target pressure or equilibrium."""


class LostParticlesError(EngineError):
    """The engine lost particles during the run."""


class SolverError(PyetcError, RuntimeError):
    """A linear solver failed or did not converge."""

    exit_code = 6


class ModelError(PyetcError, ValueError):
    """An analytic model got inputs outside its domain (negative strain, fractions outside [0, 1])."""

    exit_code = 2


class FitError(PyetcError, RuntimeError):
    """A least-squares fit failed."""

    exit_code = 6
