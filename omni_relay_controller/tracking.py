"""The tracking controller of the ROS nodes, without ROS: inputs in, torque commands out.

It holds the newest accepted odometry sample and reference trajectory and, on request,
runs the same step as the offline simulator (``omni_sim_plant.simulator``):
relay law (7) -> ``WheelMapping.torques`` -> ``WheelMapping.saturate``, evaluated at the
odometry sample's stamp. Everything a node receives goes through here, so the safety
rules (reject NaN/inf, zero quaternions, wrong frames, older stamps, bad trajectories;
zero torque without a reference or with stale odometry) are the same in the controller
node and in a deterministic bag replay. Given the same sequence of calls it returns
bit-identical torques: it keeps no wall-clock state and reads no clock.
"""

from __future__ import annotations

import math
from collections import Counter
from typing import NamedTuple

from omni_msgs_config.params import Config
from omni_msgs_config.references import ReferenceSample
from omni_msgs_config.wheels import WheelMapping
from omni_relay_controller.relay_law import ControlLaw, ControlOutput, RelayLaw
from omni_relay_controller.trajectory import TrajectoryReference

#: Rejection causes of odometry samples.
NOT_FINITE = 'not_finite'
ZERO_QUATERNION = 'zero_quaternion'
WRONG_FRAME = 'wrong_frame'
OLDER_STAMP = 'older_stamp'
#: Reasons of a command.
ENGAGED = 'engaged'
NO_REFERENCE = 'no_reference'
NO_ODOMETRY = 'no_odometry'
ODOMETRY_TIMEOUT = 'odometry_timeout'
#: An equal stamp: accepted as a duplicate (the command is answered again).
DUPLICATE = 'duplicate'
ACCEPTED = 'accepted'


class OdometrySample(NamedTuple):
    """One odometry sample in the odom (world) frame.

    ``state`` is (xi, eta, psi, xi', eta', psi') in m, m, rad, m/s, m/s, rad/s;
    ``defect`` is non-empty when the message could not be decoded faithfully (e.g.
    ``zero_quaternion``), set by ``omni_msgs_config.conversions``.
    """

    stamp_ns: int
    state: tuple
    frame_id: str = 'odom'
    child_frame_id: str = 'base_link'
    defect: str = ''


class Verdict(NamedTuple):
    """Answer to an input: accepted or not, and why (a cause name, or a defect line)."""

    accepted: bool
    reason: str
    detail: str = ''

    def __bool__(self):
        return self.accepted


class Command(NamedTuple):
    """Wheel-shaft torques (N*m) for the odometry sample stamped ``stamp_ns``.

    ``engaged`` is False when the torques are the safe zero (``reason`` says why);
    ``output`` is the law's :class:`ControlOutput` when it ran; ``reference`` the
    reference sample it tracked.
    """

    stamp_ns: int
    torques: tuple
    engaged: bool
    reason: str
    output: ControlOutput | None = None
    reference: ReferenceSample | None = None


class TrackingController:
    """Relay law (7) for a stream of odometry samples and reference trajectories.

    ``odom_timeout_s``: odometry older than this (now - stamp) gives zero torque.
    ``law`` defaults to relay law (7) with the config's gains (sigma per its unit).
    """

    def __init__(self, config: Config, law: ControlLaw | None = None, *,
                 odom_timeout_s: float, odom_frame: str = 'odom',
                 base_frame: str = 'base_link'):
        if not odom_timeout_s > 0.0:
            raise ValueError(f'odom_timeout_s must be > 0, got {odom_timeout_s}')
        self.config = config
        self.law = law or RelayLaw(config.gains, config.coefficients.kappa)
        self.wheels = WheelMapping.from_config(config)
        self.odom_timeout_ns = int(round(odom_timeout_s * 1e9))
        self.odom_frame = odom_frame
        self.base_frame = base_frame
        self.odometry: OdometrySample | None = None
        self.reference: TrajectoryReference | None = None
        self.rejected_odometry: Counter = Counter()
        self.rejected_reference: Counter = Counter()
        self.duplicates = 0
        self.commands = 0
        self.engaged_commands = 0
        self.saturated_commands = 0
        self.zero_reasons: Counter = Counter()

    @property
    def zero_torques(self) -> tuple:
        """The safe command: no torque on any wheel."""
        return (0.0,) * self.config.wheels.count

    def on_odometry(self, sample: OdometrySample) -> Verdict:
        """Accept a sample or reject it with a counted cause; never touches the torques."""
        cause, detail = None, ''
        if sample.defect:
            cause = ZERO_QUATERNION if sample.defect == ZERO_QUATERNION else NOT_FINITE
            detail = sample.defect
        elif len(sample.state) != 6 or not all(math.isfinite(v) for v in sample.state):
            cause, detail = NOT_FINITE, f'state {tuple(sample.state)}'
        elif sample.frame_id != self.odom_frame or sample.child_frame_id != self.base_frame:
            cause = WRONG_FRAME
            detail = (f'frames {sample.frame_id!r} -> {sample.child_frame_id!r}, expected '
                      f'{self.odom_frame!r} -> {self.base_frame!r}')
        elif self.odometry is not None and sample.stamp_ns < self.odometry.stamp_ns:
            cause = OLDER_STAMP
            detail = f'stamp {sample.stamp_ns} ns before the last {self.odometry.stamp_ns} ns'
        if cause is not None:
            self.rejected_odometry[cause] += 1
            return Verdict(False, cause, detail)
        if self.odometry is not None and sample.stamp_ns == self.odometry.stamp_ns:
            # A re-sent sample (the lockstep plant's retry): keep the first, answer again.
            self.duplicates += 1
            return Verdict(True, DUPLICATE)
        self.odometry = sample
        return Verdict(True, ACCEPTED)

    def on_reference(self, trajectory: TrajectoryReference, received_ns: int | None = None
                     ) -> Verdict:
        """Replace the reference, or reject a defective one whole and keep the previous.

        A zero start stamp means "start now": the trajectory starts at ``received_ns``
        (the receiving node's clock), or at the latest odometry stamp when that is None.
        """
        if not trajectory.valid:
            self.rejected_reference[trajectory.cause] += 1
            return Verdict(False, trajectory.cause, trajectory.defect)
        if trajectory.frame_id != self.odom_frame:
            self.rejected_reference[WRONG_FRAME] += 1
            return Verdict(False, WRONG_FRAME, f'frame {trajectory.frame_id!r}, expected '
                           f'{self.odom_frame!r}')
        if trajectory.start_ns == 0:
            if received_ns is None:
                received_ns = self.odometry.stamp_ns if self.odometry is not None else 0
            trajectory = trajectory.started_at(received_ns)
        self.reference = trajectory
        return Verdict(True, ACCEPTED)

    def odometry_age_ns(self, now_ns: int) -> int | None:
        """Return now - stamp of the held odometry sample, or None without one."""
        return None if self.odometry is None else int(now_ns) - self.odometry.stamp_ns

    def command(self, now_ns: int) -> Command:
        """Torques for the held odometry sample, or zero torques with the reason."""
        self.commands += 1
        sample = self.odometry
        if self.reference is None:
            reason = NO_REFERENCE
        elif sample is None:
            reason = NO_ODOMETRY
        elif int(now_ns) - sample.stamp_ns > self.odom_timeout_ns:
            reason = ODOMETRY_TIMEOUT
        else:
            reference = self.reference.sample(sample.stamp_ns)
            # The offline simulator's step, in its order (simulator._step).
            out = self.law.compute(sample.state, reference)
            tau = self.wheels.saturate(self.wheels.torques(out.u))
            self.engaged_commands += 1
            limit = self.wheels.torque_limit
            if any(abs(t) >= limit for t in tau):
                self.saturated_commands += 1
            return Command(sample.stamp_ns, tau, True, ENGAGED, out, reference)
        self.zero_reasons[reason] += 1
        stamp = sample.stamp_ns if sample is not None else int(now_ns)
        return Command(stamp, self.zero_torques, False, reason)

    @property
    def saturation_share(self) -> float:
        """Share of engaged commands with some wheel torque at the limit."""
        return self.saturated_commands / self.engaged_commands if self.engaged_commands else 0.0

    def status(self, now_ns: int) -> dict:
        """Counters and ages for diagnostics (plain values)."""
        age = self.odometry_age_ns(now_ns)
        return {
            'odometry_age_s': 'none' if age is None else f'{age * 1e-9:.6f}',
            'reference_held': str(self.reference is not None),
            'reference_end_s': 'none' if self.reference is None
            else f'{self.reference.end_ns * 1e-9:.3f}',
            'commands': str(self.commands),
            'engaged_commands': str(self.engaged_commands),
            'duplicate_odometry': str(self.duplicates),
            'saturation_share': f'{self.saturation_share:.4f}',
            **{f'rejected_odometry.{k}': str(v) for k, v in sorted(
                self.rejected_odometry.items())},
            **{f'rejected_reference.{k}': str(v) for k, v in sorted(
                self.rejected_reference.items())},
            **{f'zero_torque.{k}': str(v) for k, v in sorted(self.zero_reasons.items())},
        }
