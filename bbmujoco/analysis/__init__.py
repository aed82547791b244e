"""Analysis on a model: operating point (trim, linearization), controller design, noise
covariance (predicted and Monte Carlo).
"""
