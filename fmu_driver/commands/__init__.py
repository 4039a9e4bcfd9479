"""Subcommands of the ``fmu-driver`` CLI, one module each (see ``fmu_driver.cli``)."""
