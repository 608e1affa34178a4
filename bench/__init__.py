"""Benchmarks: ``bench/bench_<topic>.py`` each expose ``run() -> dict``; ``python -m bench.run`` merges
them into ``bench/results.json`` (see ``docs/dev/contracts.md``)."""
