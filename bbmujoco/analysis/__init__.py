"""Analysis on a model: operating point, controller design, noise covariance."""
