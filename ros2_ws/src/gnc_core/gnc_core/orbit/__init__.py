"""Astrodynamics: elements, J2 mean and periodic theory, Gauss control matrix, Cowell truth (SI)."""
