"""Rotor platform: speed profiles, unbalance forces, platform inertia, and its FMU."""
