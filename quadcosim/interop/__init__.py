"""Other tools: the scenario as an SSP archive (`ssp`), and run in OSP libcosim (`libcosim`)."""
