"""Coupling: monolithic reference, modal tables, spectra, co-simulation master, CLI."""
