"""Parameter sweeps and Monte Carlo studies: the sweep file (`parse`), its runs (`plan`), running them on Dask
(`run`, each in a `child` process), the durable record (`record`) and the summary (`summary`)."""
