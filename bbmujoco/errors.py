"""The one exception type for a user's mistake (bad parameter, path, reference, ...)."""


class UserError(ValueError):
    """A bad input from the user: the message names the value and what is allowed.

    The command line prints the message on one line and exits with status 2.
    """


class SimulationDiverged(RuntimeError):
    """The physics produced a non-finite state, MuJoCo warned, or no consistent state exists.

    The command line prints it on one line and exits with status 1.
    """


#: What to install when MuJoCo has no usable offscreen OpenGL.
EGL_HINT = "install Mesa's EGL (Debian: apt-get install libegl1 libgl1-mesa-dri)"
