//! Identification from summary tables: a fit through simulation of the rig.
