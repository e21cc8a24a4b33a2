"""One co-simulation run: the scenario file (`scenario`), the FMUs stepped by the master (`master`), the rows to a
sink (`sink`), the metrics, the figures and the result files; `runner` runs them end to end."""
