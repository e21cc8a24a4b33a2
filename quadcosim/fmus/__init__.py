"""Building the FMUs: `catalog` names them (no build dependencies), `python` builds the pythonfmu FMUs."""
