"""The run engine: composing and checking the config, assembling learners, executing
jobs in batches and workers, storing crash-safe parts and CSVs, the end summary, the command
line and the Python entry point."""
