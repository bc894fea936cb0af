"""Fitting tools as a service (issue 9): frequency machines, calibration, inverse, matching, build-out."""
