"""The ``fir-rig`` command line: the one place that wires the rig and the algorithm."""
