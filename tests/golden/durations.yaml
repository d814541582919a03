# Simulated duration of each scenario in the golden regression suite (`trackctl golden`,
# tests/test_golden.py). An entry `NAME: SECONDS` runs scenario NAME as
# `--set sim.duration=SECONDS`; `full` keeps the scenario's own sim.duration. A scenario not
# listed under `scenarios` uses `default`.
#
# Budget: the whole suite (tests/test_golden.py runs each scenario twice, for determinism)
# under ~3 minutes on 2 cores. Every shipped scenario runs in full today: each takes 0.05-0.6 s
# of wall time for its 1-3 s of simulated time, up to 4 s for the few whose step is small (docs/analysis.md,
# integration error). A run may take at most 600 000 physics steps (tests/test_golden.py); when it
# needs more, or `trackctl golden` reports a scenario slow (> 10 s per run), shorten it here (keep the interesting part: a disturbance's onset, the end of
# the trajectory) and regenerate its golden file: `trackctl golden --update NAME`.
default: full
scenarios: {}
#  ur5_long_sweep: 2.0   # example: 2 s of its 20 s
