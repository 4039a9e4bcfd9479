"""fmu-driver: the Nash & Cole LQG driver/pilot model in co-simulation with vehicle FMUs."""

__version__ = "0.1.0"
