"""The seed split of the recognition benchmarks, fixed once (docs/results.md, "Seeds").

Parameters are chosen on ``DEVELOPMENT`` seeds only; the benchmarks report on their own
seeds and on ``FRESH`` seeds, which no parameter was ever chosen on or looked at before the
measurement they report.
"""

DEVELOPMENT = range(0, 1000)
"""Tuning and exploration (every probe of a parameter runs here)."""
RECOGNITION = range(1000, 1050)
"""``benchmarks/recognition.py``'s own seeds (reported since session 1)."""
ROBUSTNESS = range(2000, 2050)
"""``benchmarks/robustness.py``'s own seeds (20 per point; 50 wandering demonstrators)."""
FRESH = range(3000, 3050)
"""Fresh seeds: the generalisation check of both benchmarks."""
