"""Rigid rotor platform FMU: the pythonfmu slave (fmu_resources/) of the kernel's
platform stepper (:mod:`ssi_kernel.platform_stepper`)."""
