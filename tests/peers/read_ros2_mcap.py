#!/usr/bin/env python3
"""Reads a ROS 2 recording (`vservo run --record F --record-format ros2`) with two
readers this project did not write, and prints what each decoded as one JSON object:

  rosbags            the typestore built from the file's own ros2msg schemas;
  mcap_ros2          Foxglove's Python decoder (mcap-ros2-support).

Nothing here starts a DDS participant: it only reads a file.
"""
import json, math, sys
from pathlib import Path

from rosbags.highlevel import AnyReader
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory


def yaw(q):
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def summarise(messages):
    """messages: (topic, schema name, decoded message) in file order."""
    out = {"counts": {}, "types": {}}
    commands, twists = [], []
    for topic, schema, m in messages:
        out["counts"][topic] = out["counts"].get(topic, 0) + 1
        out["types"][topic] = schema
        if topic == "/vservo/command":
            commands.append((m.v_m_s, m.omega_rad_s, m.header.stamps.control_out_ns))
        elif topic == "/cmd_vel":
            t = m.header.stamp
            twists.append((m.twist.linear.x, m.twist.angular.z, t.sec * 10**9 + t.nanosec))
        elif topic == "/vservo/drive_state":
            p = m.true_pose
            out["last_true_pose"] = [p.x_m, p.y_m, p.theta_rad]
        elif topic == "/odom":
            p = m.pose.pose
            out["last_odom"] = [p.position.x, p.position.y, yaw(p.orientation)]
            out["odom_frames"] = [m.header.frame_id, m.child_frame_id]
        elif topic == "/tf":
            out["tf_frames"] = [m.transforms[0].header.frame_id, m.transforms[0].child_frame_id]
        elif topic == "/path":
            last = m.poses[-1].pose
            out["path_poses"] = len(m.poses)
            out["path_end"] = [last.position.x, last.position.y, yaw(last.orientation)]
        elif topic == "/camera/image/compressed":
            out.setdefault("image_formats", set()).add(m.format)
            out["image_bytes"] = out.get("image_bytes", 0) + len(m.data)
        elif topic == "/vservo/epipoles":
            out.setdefault("methods", {})
            out["methods"][m.method] = out["methods"].get(m.method, 0) + 1
    out["image_formats"] = sorted(out.get("image_formats", []))
    out["commands_unlike_cmd_vel"] = sum(1 for c, w in zip(commands, twists) if c != w)
    return out


def with_rosbags(path):
    with AnyReader([path]) as reader:
        for conn, _, raw in reader.messages():
            yield conn.topic, conn.msgtype, reader.deserialize(raw, conn.msgtype)


def with_mcap_ros2(path):
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for schema, channel, _, m in reader.iter_decoded_messages(log_time_order=False):
            yield channel.topic, schema.name, m


def main():
    path = Path(sys.argv[1])
    print(json.dumps({"rosbags": summarise(with_rosbags(path)),
                      "mcap_ros2": summarise(with_mcap_ros2(path))}))


if __name__ == "__main__":
    main()
