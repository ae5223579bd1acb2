"""Training: PPO (one jitted update), the curriculum and the privileged training signals, the chunked loop
with resume (job), and the `python -m isli.train` command."""
