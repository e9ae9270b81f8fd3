"""Soil impedance: tables, rational fits (Q^-1 P, vector fitting), the state-space soil
model with deflation and passivity, built-in datasets and sources, and the soil FMU."""

from .model import ModelError, SoilModel
from .tables import ImpedanceTable, TableError, read_table

__all__ = ["ImpedanceTable", "ModelError", "SoilModel", "TableError", "read_table"]
