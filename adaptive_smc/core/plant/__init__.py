"""The truth plant (brief §5): rigid body and motors (:mod:`.rigid_body`), Vicon-like sensing
(:mod:`.sensors`) and the batched simulator composing them with the environment
(:mod:`.simulator`).

A regular package (with this file) so that ``find_packages`` in ``setup.py`` installs it: a
colcon/pip install without it had no ``adaptive_smc.core.plant``.
"""
