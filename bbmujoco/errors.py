"""The project's exception types. Library code raises them; only the command line prints them.

Each message is one line that names the bad value and what is allowed. The command line
prints it after ``bbmujoco: error:`` and exits with status 2 for a :class:`UserError` (the
input was wrong) or 1 for a :class:`ComputationFailed` (the input was valid, the computation
did not get through).
"""


class BBMujocoError(Exception):
    """Base of every error the project raises on purpose."""


class UserError(BBMujocoError, ValueError):
    """A bad input from the user: a parameter, a path, a reference, a run file, an option."""


class ParameterError(UserError):
    """A parameter file that cannot be read, an unknown parameter or an invalid value."""


class InvalidReference(UserError):
    """A ball reference that is not a valid schedule or leaves the beam."""


class OutputPathError(UserError):
    """An output file or folder that cannot be written where it was asked for."""


class RunFileError(UserError):
    """A run file (``.npz``) that is missing or malformed."""


class ComputationFailed(BBMujocoError, RuntimeError):
    """Valid input, but the computation did not get through."""


class SimulationDiverged(ComputationFailed):
    """The physics produced a non-finite state, MuJoCo warned, or no consistent state exists."""


class TrimNotConverged(ComputationFailed):
    """The trim iteration found no voltage holding the beam level."""


class RenderUnavailable(UserError):
    """No usable OpenGL for offscreen rendering: the machine lacks a library to install."""


#: What to install when MuJoCo has no usable offscreen OpenGL.
EGL_HINT = "install Mesa's EGL (Debian: apt-get install libegl1 libgl1-mesa-dri)"
