"""Write test/data/section4_lockstep: 2 s of the Section 4 circle at 500 Hz, as a bag.

How it is made (C's ROS harness was not ready when this file was written): an
in-process lockstep loop passes every message through CDR exactly as the nodes do:
plant state -> ``conversions.sample_to_odometry`` -> CDR (rosbags) -> decoded ->
``TrackingController`` (on_odometry, command at the sample stamp) ->
``conversions.torques_to_joint_state`` -> CDR -> decoded -> torques applied to model (2)
for one period (RK4, zero-order hold). The messages are written with
:class:`omni_relay_controller.bags.bagio.BagWriter`, receive stamps = sim time.
Run: .venv/bin/python test/data/make_section4_bag.py [--output DIR]
"""

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from omni_msgs_config import conversions  # noqa: E402
from omni_msgs_config.contract import DEFAULT_WHEEL_NAMES  # noqa: E402
from omni_msgs_config.params import load_config  # noqa: E402
from omni_msgs_config.references import make_reference  # noqa: E402
from omni_msgs_config.wheels import WheelMapping  # noqa: E402
from omni_relay_controller.bags import bagio  # noqa: E402
from omni_relay_controller.tracking import TrackingController  # noqa: E402
from omni_relay_controller.trajectory import TrajectoryReference  # noqa: E402
from omni_sim_plant.dynamics import integrate_zoh, PlantModel, substeps_for  # noqa: E402
from omni_sim_plant.simulator import initial_state  # noqa: E402

CONFIG = ROOT / 'config' / 'paper_volt.yaml'
RATE_HZ = 500.0
DURATION_S = 2.0
START_NS = 1_000_000_000  # sim time of the first sample (a zero stamp means "now")
REFERENCE_STEP_NS = 10_000_000


def _roundtrip(msg, msgtype):
    """Serialize an rclpy message to CDR and decode it as rosbags reads it back.

    rclpy's serialize_message (Fast DDS here) returns 8 bytes more than a publisher puts
    on the wire for a JointState (measured: 116 vs 108 bytes), which rosbags refuses;
    so the rclpy bytes are decoded leniently and re-encoded by rosbags, which gives the
    wire's 108 bytes.
    """
    from rclpy.serialization import serialize_message
    raw = serialize_message(msg)
    store = bagio.typestore()
    msgdef = store.get_msgdef(msgtype)
    decoded, _ = msgdef.deserialize_cdr_le(raw[4:], 0, msgdef.cls, store)
    data = bagio.serialize(decoded, msgtype)
    return data, bagio.deserialize(data, msgtype)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--output', default=str(Path(__file__).parent / 'section4_lockstep'))
    args = parser.parse_args(argv)
    config = load_config(CONFIG)
    period_ns = int(round(1e9 / RATE_HZ))
    steps = int(round(DURATION_S * RATE_HZ))
    reference = make_reference(config.reference)
    trajectory = TrajectoryReference.from_reference(
        reference, START_NS, REFERENCE_STEP_NS,
        int((DURATION_S + 1.0) * 1e9 / REFERENCE_STEP_NS))
    model = PlantModel.from_config(config)
    wheels = WheelMapping.from_config(config)
    substeps = substeps_for(1.0 / RATE_HZ, config.simulation.integration_substep)
    state = initial_state(reference, config.simulation.initial_error,
                          config.simulation.initial_velocity_error)
    state = tuple(state)
    # The reference is the circle at sim time START_NS + t: start the robot there.
    pos0 = reference.sample(START_NS * 1e-9)
    pos_t0 = reference.sample(0.0)
    shift = [a - b for a, b in zip(pos0.position + pos0.velocity,
                                   pos_t0.position + pos_t0.velocity)]
    state = tuple(s + d for s, d in zip(state, shift))
    controller = TrackingController(config, odom_timeout_s=0.01)
    writer = bagio.BagWriter(args.output, compression='zstd', overwrite=True,
                             custom_data={**bagio.run_metadata(str(CONFIG)),
                                          bagio.CUSTOM_PREFIX + 'generator':
                                          'test/data/make_section4_bag.py (in-process lockstep)'})
    writer.add_topic('/odom', 'nav_msgs/msg/Odometry')
    writer.add_topic('/reference', 'trajectory_msgs/msg/MultiDOFJointTrajectory')
    writer.add_topic('/wheel_torques', 'sensor_msgs/msg/JointState')
    data, msg = _roundtrip(conversions.reference_to_trajectory(trajectory),
                           'trajectory_msgs/msg/MultiDOFJointTrajectory')
    writer.write('/reference', START_NS - 1000, data)
    controller.on_reference(conversions.trajectory_to_reference(msg))
    for k in range(steps):
        stamp = START_NS + k * period_ns
        data, msg = _roundtrip(conversions.sample_to_odometry(stamp, state),
                               'nav_msgs/msg/Odometry')
        writer.write('/odom', stamp, data)
        controller.on_odometry(conversions.odometry_to_sample(msg))
        command = controller.command(stamp)
        data, msg = _roundtrip(conversions.torques_to_joint_state(
            command.stamp_ns, command.torques, DEFAULT_WHEEL_NAMES), 'sensor_msgs/msg/JointState')
        writer.write('/wheel_torques', stamp + 1000, data)
        tau = conversions.joint_state_to_torques(msg, DEFAULT_WHEEL_NAMES)
        state = integrate_zoh(model, state, wheels.generalized_forces(tau), 1.0 / RATE_HZ,
                              substeps)
    writer.close()
    print(bagio.describe(bagio.open_bag(args.output)))


if __name__ == '__main__':
    main()
