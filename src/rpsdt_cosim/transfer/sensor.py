"""The 6-axis force/torque sensor between a specimen and the robot flange.

Modelled on the open-source iCub IIT FT sensor the paper used (strain gauges, 16-bit ADC, UDP stream):

* rate 1 kHz; full scale +-1500 N and +-25 N m; one count of a 16-bit converter over the full range as
  the resolution (2 x 1500 N / 2^16 = 0.046 N, 2 x 25 N m / 2^16 = 0.76 mN m);
* a constant bias (strain-gauge offsets and the unloaded tool) and white Gaussian noise, 0.2 N and
  0.005 N m standard deviation per channel;
* each sample is ``quantise(clip(true + bias + noise))`` minus the tare offset; a channel at full scale
  flags the sample as saturated.

The value of a pseudostep (:meth:`FtSensor.measure_static`) is the mean of the last ``window_samples``
samples, 100 by default: the last 100 ms of the settling time ``t_s``, when the robot is at rest, which
cuts the noise to 0.2 N / sqrt(100) = 0.02 N (and the moment noise to 0.5 mN m), below the resolution,
while 100 ms at rest are available in every pseudostep (``t_s`` = 1 s in the paper).

:meth:`FtSensor.tare` with the sensor unloaded (no contact; whatever hangs on it included) stores the
mean of a window as the offset subtracted from later samples, so the residual bias is noise/sqrt(N) and
half a count. Drift of the bias with temperature and time is not modelled.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from rpsdt_cosim import kernels
from rpsdt_cosim.errors import TransferError
from rpsdt_cosim.kernels.sensor import digitised_stream
from rpsdt_cosim.scenario.transfer_tables import FtSensorParams as FtSensorParams  # [transfer.sensor], re-exported
from rpsdt_cosim.spatial import Pose, Vector, Wrench

_COUNTS = 2**16


def _six(force: Sequence[float], torque: Sequence[float]) -> Vector:
    return np.array([*force, *torque], dtype=float)


@dataclass(frozen=True)
class FtSensorState:
    """The sensor's memory: random generator state, tare offset, counters."""

    rng_state: dict[str, Any]
    tare_offset: tuple[float, ...]
    samples_taken: int
    saturated_samples: int
    last_saturated: bool

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able values, for checkpoints."""
        return {**asdict(self), "tare_offset": list(self.tare_offset)}

    @staticmethod
    def from_dict(data: dict[str, Any]) -> FtSensorState:
        """The state :meth:`to_dict` wrote."""
        return FtSensorState(**{**data, "tare_offset": tuple(data["tare_offset"])})


class FtSensor:
    """A simulated 6-axis F/T sensor with a reproducible noise stream.

    Parameters
    ----------
    params
        Sensor characteristics.
    seed
        Seed of the noise generator (``numpy.random.default_rng``).
    """

    def __init__(self, params: FtSensorParams | None = None, seed: int = 1) -> None:
        self.params = params if params is not None else FtSensorParams()
        p = self.params
        self._rng = np.random.default_rng(seed)
        self._bias = _six(p.bias_force_n, p.bias_torque_nm)
        self._std = np.repeat([p.force_noise_std_n, p.torque_noise_std_nm], 3)
        self._range = np.repeat([p.force_range_n, p.torque_range_nm], 3)
        self._lsb = np.repeat([p.force_resolution_n, p.torque_resolution_nm], 3)
        self._offset = np.zeros(6)
        self._tiles: dict[str, Vector] = {}
        self._samples = 0
        self._saturated_samples = 0
        self._last_saturated = False

    @property
    def pose_flange_sensor(self) -> Pose:
        """Pose of the sensor frame in the robot flange frame (T_flange_sensor)."""
        return self.params.pose_flange_sensor

    @property
    def saturated(self) -> bool:
        """True if any channel of the last sample was at full scale."""
        return self._last_saturated

    @property
    def saturated_samples(self) -> int:
        """How many samples so far had a channel at full scale."""
        return self._saturated_samples

    def sample(self, true_wrench_sensor: Wrench) -> Wrench:
        """One sample of the stream for the true wrench (sensor frame, about its origin; N, N m)."""
        return Wrench.from_array(self._sample_array(true_wrench_sensor.as_array(), 1)[0])

    def sample_block(self, true_wrench_sensor: Wrench, n_samples: int) -> Vector:
        """``n_samples`` consecutive samples of a constant true wrench as an (n, 6) array ``[f, m]``.

        The same stream as ``n_samples`` calls of :meth:`sample`, at a fraction of the cost (one robot
        cycle of 12 ms is 12 samples at 1 kHz).
        """
        return self._sample_array(true_wrench_sensor.as_array(), n_samples)

    def sample_path(self, true_wrenches_sensor: Vector, samples_per_row: int) -> Vector:
        """``samples_per_row`` samples of each row of a piecewise-constant true wrench, (m * per_row, 6).

        ``true_wrenches_sensor`` (m, 6) ``[f, m]`` in the sensor frame, e.g. one row per 12 ms robot cycle.
        The same stream, to the bit, as :meth:`sample_block` called for each row in turn: one draw of the
        generator for a whole motion instead of one per cycle.
        """
        true = np.asarray(true_wrenches_sensor, dtype=float).reshape(-1, 6)
        m = true.shape[0]
        if samples_per_row < 1 or m < 1:
            raise TransferError(f"the sensor needs samples_per_row >= 1 and at least one wrench, got "
                                f"{samples_per_row} and {m}")
        n = m * samples_per_row
        # Row-major draws: sample j of row i is draw i * per_row + j, as in successive sample_block calls.
        noise = self._rng.standard_normal((n, 6))
        if kernels.enabled():  # the same operations per sample in one compiled pass
            samples, n_saturated, last = digitised_stream(np.ascontiguousarray(true), samples_per_row, noise,
                                                          self._bias, self._std, self._range, self._lsb, self._offset)
            self._count(n, n_saturated, last)
            out: Vector = samples
            return out
        noise *= self._per_channel("std", n)
        raw = np.repeat(true + self._bias, samples_per_row, axis=0)
        raw += noise
        return self._digitise(raw)

    def stream_inputs(self, n_samples: int) -> tuple[Vector, Vector]:
        """The next ``n_samples`` standard normal draws (n, 6) of the noise stream and the channels' bias,
        std, full scale, count and tare offset (5, 6): what :func:`.kernels.sensor.digitised_stream` takes.
        The caller books the samples with :meth:`count_samples` (as :meth:`sample_path` does)."""
        if n_samples < 1:
            raise TransferError(f"the sensor needs n_samples >= 1, got {n_samples}")
        noise = self._rng.standard_normal((n_samples, 6))
        return noise, np.stack((self._bias, self._std, self._range, self._lsb, self._offset))

    def count_samples(self, n: int, n_saturated: int, last_saturated: bool) -> None:
        """Book ``n`` samples taken outside :meth:`sample_path`, ``n_saturated`` of them at full scale."""
        self._count(n, n_saturated, last_saturated)

    def sample_window(self, true_wrench_sensor: Wrench, n_samples: int) -> list[Wrench]:
        """:meth:`sample_block` as a list of wrenches."""
        return [Wrench.from_array(row) for row in self.sample_block(true_wrench_sensor, n_samples)]

    def measure_static(self, samples: Sequence[Wrench]) -> Wrench:
        """The pseudostep's measurement: the mean of the last ``window_samples`` of ``samples``.

        ``samples`` are the stream over the settling time, oldest first; the window must be at rest.
        """
        n = self.params.window_samples
        if len(samples) < n:
            raise TransferError(f"a static measurement averages the last {n} samples "
                                f"({n * self.params.sample_period_s * 1e3:.0f} ms) but got {len(samples)}; "
                                "lengthen the settling time or shorten the sensor window")
        window = np.array([s.as_array() for s in samples[len(samples) - n:]])
        return Wrench.from_array(window.mean(axis=0))

    def measure_static_array(self, samples: Vector) -> Wrench:
        """:meth:`measure_static` of samples given as an (n, 6) array ``[f, m]``, oldest first."""
        rows = np.asarray(samples, dtype=float).reshape(-1, 6)
        n = self.params.window_samples
        if rows.shape[0] < n:
            return self.measure_static([Wrench.from_array(row) for row in rows])  # raises, naming the numbers
        return Wrench.from_array(rows[rows.shape[0] - n :].mean(axis=0))

    def tare(self, true_wrench_sensor: Wrench | None = None) -> Wrench:
        """Zero the sensor under its present load (default none) from a window of samples.

        Returns the offset now subtracted from every sample (sensor frame).
        """
        true = Wrench.zero() if true_wrench_sensor is None else true_wrench_sensor
        self._offset = np.zeros(6)
        raw = self._sample_array(true.as_array(), self.params.window_samples)
        # The sensor's firmware subtracts whole counts, so later samples stay on the converter's grid.
        self._offset = np.round((raw.mean(axis=0) - true.as_array()) / self._lsb) * self._lsb
        return Wrench.from_array(self._offset)

    def state(self) -> FtSensorState:
        """The sensor's memory (the generator state is a copy: numpy builds a new dict of ints per call)."""
        return FtSensorState(dict(self._rng.bit_generator.state), tuple(map(float, self._offset)),
                             self._samples, self._saturated_samples, self._last_saturated)

    def restore(self, state: FtSensorState | dict[str, Any]) -> None:
        """Continue from ``state`` (or its :meth:`FtSensorState.to_dict`): the noise stream resumes exactly."""
        if isinstance(state, dict):
            state = FtSensorState.from_dict(state)
        self._rng.bit_generator.state = copy.deepcopy(state.rng_state)
        self._offset = np.array(state.tare_offset, dtype=float)
        self._samples = state.samples_taken
        self._saturated_samples = state.saturated_samples
        self._last_saturated = state.last_saturated

    def _sample_array(self, true6: Vector, n: int) -> Vector:
        # true6 is one wrench (6,) for all n samples, or one per sample (n, 6): the sums are the same per row.
        if n < 1:
            raise TransferError(f"the sensor needs n_samples >= 1, got {n}")
        noise = self._rng.standard_normal((n, 6)) * self._std
        return self._digitise(true6 + self._bias + noise)

    def _per_channel(self, name: str, n: int) -> Vector:
        """A per-channel constant tiled to (n, 6): numpy broadcasts a (6,) row over many rows 3x slower."""
        tiled = self._tiles.get(name)
        if tiled is None or tiled.shape[0] < n:
            row = {"std": self._std, "range": self._range, "lsb": self._lsb}[name]
            tiled = np.tile(row, (max(n, 4096), 1))
            self._tiles[name] = tiled
        return tiled[:n]

    def _digitise(self, raw: Vector) -> Vector:
        """Clip at full scale, flag saturation, quantise to counts and subtract the tare: (n, 6) samples."""
        n = raw.shape[0]
        full_scale = self._per_channel("range", n)
        if np.less(np.abs(raw), full_scale).all():
            # Nothing at full scale (the usual case): clipping is the identity and no sample is flagged.
            clipped, n_saturated, last = raw, 0, False
        else:
            clipped = np.clip(raw, -self._range, self._range)
            saturated = np.any(np.abs(clipped) >= self._range, axis=1)
            n_saturated, last = int(np.count_nonzero(saturated)), bool(saturated[-1])
        lsb = self._per_channel("lsb", n)
        counts = np.round(clipped / lsb)
        counts *= lsb
        counts -= self._offset  # (6,) over (n, 6): the same subtraction per sample as sample_block's
        self._count(n, n_saturated, last)
        return np.asarray(counts)

    def _count(self, n: int, n_saturated: int, last_saturated: bool) -> None:
        """Book ``n`` samples taken, ``n_saturated`` of them at full scale, the last one so or not."""
        self._samples += n
        self._saturated_samples += n_saturated
        self._last_saturated = last_saturated
