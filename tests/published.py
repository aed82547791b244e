"""The course report's published numbers: references that tests check computed values against."""

import numpy as np

#: Trim voltage at r = 0.5 m (bbsetup.m Uoffset), V
PUBLISHED_U0 = 0.68772
#: Linearization at r = 0.5 m (bbsetup.m Alin, Blin)
PUBLISHED_A = np.array(
    [[0, 1, 0, 0], [0, -9.0169, -14.818, 0], [0, 0, 0, 1], [-0.20967, 0, 0, 0]], dtype=float
)
PUBLISHED_B = np.array([0, 52.913, 0, 0], dtype=float)
PUBLISHED_B_COLUMN = PUBLISHED_B.reshape(4, 1)
#: LQR gain for R1 = diag(1, 0, 4, 0), rho = 0.1 (bbsetup.m Kcontrol)
PUBLISHED_K = np.array([3.5229, 0.23233, -6.6108, -14.586])
#: Kalman observer gain (bbsetup.m Kobserver)
PUBLISHED_KO = np.array(
    [[100.56, -0.0010507], [5055.9, -0.074048], [-0.0069212, 0.4042], [-0.211, 0.081691]]
)
#: Motor-noise intensity, 1 % of 4 V, V^2 s; measurement intensities (observer.m RR)
PUBLISHED_SW = 1.6e-3
PUBLISHED_SV = np.diag([1.26e-7, 8.3e-7])
