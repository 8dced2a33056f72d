"""The simulated plant flown by the vehicle double, without ROS.

:class:`DoubleStepper` is one physics step of a one-flight
:class:`~adaptive_smc.core.plant.simulator.BatchPlant` whose rotors the double commands: until
the double is first engaged the vehicle is held at its initial pose (state frozen, plant clock
stopped) — the flight starts when the autopilot hands control to the offboard controller. The
plant node (mavlink mode) and :class:`DoubleRunner` both step with it.

:class:`DoubleRunner` steps it in real time on a thread — a MAVLink vehicle a bridge test can
fly against::

    with DoubleRunner.create(VehicleDoubleParams(url="udpout:127.0.0.1:15000")) as runner:
        ...  # talk MAVLink to it; runner.state(), runner.flying
"""

from __future__ import annotations

import threading
import time

import numpy as np

from ...core.plant.simulator import BatchPlant, PlantParams
from ..autopilot import profile_named
from ..link import MavlinkLink, SigningConfig, signing_key, signing_key_from_file
from .params import VehicleDoubleParams
from .vehicle_double import AUTOPILOT_COMPONENT, SimulatedAutopilot


class DoubleStepper:
    """Step a plant (B = 1) with the rotor commands of ``double`` (module docstring)."""

    def __init__(self, double: SimulatedAutopilot) -> None:
        self.double = double
        self.flying = False
        """The double has been engaged since the start (or the last :meth:`reset`)."""

    def reset(self) -> None:
        """A new flight: hold the vehicle at its initial pose until the double is engaged."""
        self.flying = False

    def released(self) -> bool:
        """Whether the vehicle flies: the double has been engaged (latched)."""
        self.flying = self.flying or self.double.engaged
        return self.flying

    def step(self, plant: BatchPlant) -> bool:
        """One physics step of ``plant`` (none while held); whether the vehicle flies. The
        double sees the state either way (its telemetry)."""
        flying = self.released()
        command = self.double.rotor_command(plant.state[0], plant.dt_s)
        if flying:
            plant.set_rotor_command(command[None, :])
            plant.step()
        return flying


def signing_config(params: VehicleDoubleParams) -> SigningConfig | None:
    """The link's signing from ``signing_key_file`` or ``signing_key`` (None: no signing)."""
    if params.signing_key_file:
        return SigningConfig(signing_key_from_file(params.signing_key_file,
                                                   "mavlink.signing_key_file"))
    if params.signing_key:
        return SigningConfig(signing_key(params.signing_key, "mavlink.signing_key"))
    return None


def create_double(params: VehicleDoubleParams, plant_params: PlantParams) -> SimulatedAutopilot:
    """The double of ``params`` on its own (not yet started) link, flying ``plant_params``'
    true vehicle."""
    link = MavlinkLink(params.url, params.system_id, AUTOPILOT_COMPONENT,
                       signing=signing_config(params))
    return SimulatedAutopilot(profile_named(params.autopilot), link, plant_params.vehicle, params)


class DoubleRunner:
    """The plant and the double in real time on a thread (module docstring).

    Args:
        plant: the plant (one flight).
        double: its autopilot; :meth:`start` starts it and the thread.
    """

    def __init__(self, plant: BatchPlant, double: SimulatedAutopilot) -> None:
        self._plant = plant
        self._stepper = DoubleStepper(double)
        self._lock = threading.Lock()
        self._running = False
        self._thread: threading.Thread | None = None

    @classmethod
    def create(cls, params: VehicleDoubleParams, plant_params: PlantParams | None = None,
               seed: int = 0) -> DoubleRunner:
        """A runner over a new plant (default :class:`PlantParams`) and double."""
        plant_params = plant_params or PlantParams()
        return cls(BatchPlant([plant_params], [seed]), create_double(params, plant_params))

    @property
    def double(self) -> SimulatedAutopilot:
        """The simulated autopilot."""
        return self._stepper.double

    @property
    def flying(self) -> bool:
        """The vehicle has been released (the double was engaged)."""
        return self._stepper.flying

    def state(self) -> np.ndarray:
        """A copy of the true state (17,), ENU/FLU."""
        with self._lock:
            return self._plant.state[0].copy()

    @property
    def crashed(self) -> bool:
        """The plant flagged a crash."""
        return bool(self._plant.crashed[0])

    def start(self) -> None:
        """Start the double and the physics thread."""
        self.double.start()
        self._running = True
        self._thread = threading.Thread(target=self._loop, name="double-physics", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        """Stop the physics thread and the double."""
        self._running = False
        if self._thread is not None:
            self._thread.join(timeout=2.0)
            self._thread = None
        self.double.stop()

    def _loop(self) -> None:
        dt = self._plant.dt_s
        next_tick = time.perf_counter()
        while self._running:
            with self._lock:
                self._stepper.step(self._plant)
            next_tick += dt
            delay = next_tick - time.perf_counter()
            if delay > 0:
                time.sleep(delay)
            elif delay < -0.1:  # far behind (a loaded machine): do not try to catch up
                next_tick = time.perf_counter()

    def __enter__(self) -> DoubleRunner:
        self.start()
        return self

    def __exit__(self, *_exc) -> None:
        self.stop()
