"""Perturbation plugins: ``none`` and ``image``."""
