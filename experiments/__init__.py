"""The command-line modules (``python -m experiments.NAME``): argument parsing over library calls."""

# every command, each ``python -m experiments.NAME`` (the README's table, the start-up benchmark
# and the help test read this list)
COMMANDS = (
    "demo",
    "instances",
    "solve",
    "generate_data",
    "dataset_stats",
    "pack_data",
    "train",
    "score",
    "sweep",
    "figures",
    "compare",
    "recheck",
    "pack_runs",
)
