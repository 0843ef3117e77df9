"""Sim clock, lockstep protocol, orchestrator and demo graph of the GNC simulation."""
