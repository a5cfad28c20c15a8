"""The command line's exit codes (`simulation.EXIT_*`, what each means: `simulation.EXIT_MEANINGS`),
here so that the command line can exit with them without importing the simulation layer (JAX):
a bad-input error needs no JAX (issue 21)."""

EXIT_DONE, EXIT_INTERNAL, EXIT_BAD_INPUT, EXIT_STOPPED = 0, 1, 2, 3
#: a fault of the environment, not of the input: a sweep's --scheduler cannot be reached or was lost
EXIT_ENVIRONMENT = 4
