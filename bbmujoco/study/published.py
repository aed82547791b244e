"""Numbers from the course report that the study runs at or shows beside its own.

Only what the report publishes and the study uses as such: the voltages it ran its open-loop
experiments at, and the covariances and spreads its tables print (text, to be shown).
"""

#: The report's rounded trim voltage (its bbsetup.m ``Uoffset``): E4 runs at it as the report did.
PUBLISHED_OFFSET_V = 0.68772
#: The offset of the report's Fig. 9, a little above the trim.
FIG9_OFFSET_V = 0.688
PUBLISHED_LYAPUNOV = ("6.2e-4", "0.11", "9.1e-6", "3.6e-6")
PUBLISHED_SIMULINK = ("5.2e-4", "0.097", "2.9e-6", "2.0e-6")
#: The report's 10 % noise run: std of r (mm), theta (deg), V (V, "about 1")
PUBLISHED_NOISE_10PCT = (16.0, 13.0, 1.0)
