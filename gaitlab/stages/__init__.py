"""Stage functions: ``gaitlab.stages.<stage>.run(input, outdir, **options) -> dict``.

Each stage reads its input (a recording, a trial directory, or an earlier stage's output
directory), computes, and writes ``outdir/results.json`` plus CSV tables and PNG figures,
all atomically (see ``docs/dev/contracts.md``).  The CLI and the pipeline call the same
``run``.
"""
