"""bbmujoco: the ball-and-beam optimal-control study on MuJoCo physics."""

__version__ = "0.1.0"
