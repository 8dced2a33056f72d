"""Aerodynamic and environmental effects of the truth plant (brief §5), each switchable.

Every model is a compiled scalar kernel (:mod:`adaptive_smc.core.jit`) of the geometry of one
rotor or one component (or a step of a seeded stochastic process);
:mod:`adaptive_smc.core.plant.simulator` composes them per flight inside its step kernel.
"""
