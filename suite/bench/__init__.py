"""Benchmarks: ``python -m suite.bench env`` (throughput of the world against the naive reference)."""

#: every file ``python -m suite.bench`` writes into ``results/bench/``, which the package ships a
#: copy of in ``suite/data/bench/`` (env: ``env.csv`` and ``roofline.csv``; learners:
#: ``learners.csv`` and ``scaling.csv``; costs: ``costs.csv``)
FILES = ("env.csv", "roofline.csv", "learners.csv", "scaling.csv", "costs.csv")
