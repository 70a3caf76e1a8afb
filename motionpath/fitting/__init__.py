"""A take (positions recorded over time) as a path of few keys, within a tolerance of every
sample (docs/fitting.md). One concept per module:

- `clean`: dropped samples, the take's noise, outlier candidates (Hampel's identifier);
- `lsq`: the least-squares cubic spline on given knots (B-spline basis, banded normal equations);
- `knots`: the knots, by insertion where the deviation is worst and removal where not needed;
- `keys`: the spline as keys that are it exactly (natural keys at rest, Hermite with tangents);
- `fit`: all of it, verified on the path file as motionpath loads it (`fit_take`).
"""
