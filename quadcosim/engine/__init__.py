"""The compiled co-simulation engine: the master's fixed-step loop in C (loop.c), built and cached by build.py, run
through ctypes by compiled.py, for scenarios whose FMUs are all native (quadcosim.cosim.master picks it).

This package's top level imports nothing, so that the command line can name the choices without loading numpy.
"""

# Which loop runs a scenario (`[scenario] engine`, `--engine`): "auto" (the compiled engine when no FMU is a Python
# FMU and a C compiler is there, else the Python master), "compiled", or "python" (the master's own loop).
ENGINES = ("auto", "compiled", "python")
