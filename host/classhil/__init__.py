"""classhil: closed-loop hardware-in-the-loop test system for CubeSats.

Subpackages:
  classhil.core      physics (C, through cffi): orbit, environment, attitude, Simulation
  classhil.protocol  the binary protocol codec, generated from protocol/spec
  classhil.fsw       the flight-computer emulator
  classhil.cli       the `classhil` command
"""
__version__ = "0.1.0"
