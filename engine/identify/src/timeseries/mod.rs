//! Identification from time series: regressor least squares over the base parameters.
