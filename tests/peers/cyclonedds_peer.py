#!/usr/bin/env python3
"""A ROS 2 peer on Eclipse Cyclone DDS (PyPI `cyclonedds`), for the ROS 2 tests.

It speaks the ROS 2 wire format itself (topics `rt/<name>`, types
`<pkg>::msg::dds_::<Name>_`, plain CDR), so no ROS 2 installation is needed.
Run it only inside a network namespace of its own (tests do: DDS multicasts).

Modes:
  base    a differential-drive base: takes cmd_vel (Twist or TwistStamped), prints
          every command as a JSON line, integrates it and publishes nav_msgs/Odometry.
  camera  publishes sensor_msgs/Image or CompressedImage and CameraInfo from files.
"""
import argparse, json, math, signal, sys, time
from dataclasses import dataclass, field

from cyclonedds.domain import DomainParticipant
from cyclonedds.topic import Topic
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.core import Qos, Policy
from cyclonedds.util import duration
from cyclonedds.idl import IdlStruct
import cyclonedds.idl.types as t


def ros(pkg, name):
    return f"{pkg}::msg::dds_::{name}_"


@dataclass
class Time(IdlStruct, typename=ros("builtin_interfaces", "Time")):
    sec: t.int32 = 0
    nanosec: t.uint32 = 0


@dataclass
class Header(IdlStruct, typename=ros("std_msgs", "Header")):
    stamp: Time = field(default_factory=Time)
    frame_id: str = ""


@dataclass
class Vector3(IdlStruct, typename=ros("geometry_msgs", "Vector3")):
    x: t.float64 = 0.0
    y: t.float64 = 0.0
    z: t.float64 = 0.0


@dataclass
class Twist(IdlStruct, typename=ros("geometry_msgs", "Twist")):
    linear: Vector3 = field(default_factory=Vector3)
    angular: Vector3 = field(default_factory=Vector3)


@dataclass
class TwistStamped(IdlStruct, typename=ros("geometry_msgs", "TwistStamped")):
    header: Header = field(default_factory=Header)
    twist: Twist = field(default_factory=Twist)


@dataclass
class Point(IdlStruct, typename=ros("geometry_msgs", "Point")):
    x: t.float64 = 0.0
    y: t.float64 = 0.0
    z: t.float64 = 0.0


@dataclass
class Quaternion(IdlStruct, typename=ros("geometry_msgs", "Quaternion")):
    x: t.float64 = 0.0
    y: t.float64 = 0.0
    z: t.float64 = 0.0
    w: t.float64 = 1.0


@dataclass
class Pose(IdlStruct, typename=ros("geometry_msgs", "Pose")):
    position: Point = field(default_factory=Point)
    orientation: Quaternion = field(default_factory=Quaternion)


@dataclass
class PoseWithCovariance(IdlStruct, typename=ros("geometry_msgs", "PoseWithCovariance")):
    pose: Pose = field(default_factory=Pose)
    covariance: t.array[t.float64, 36] = field(default_factory=lambda: [0.0] * 36)


@dataclass
class TwistWithCovariance(IdlStruct, typename=ros("geometry_msgs", "TwistWithCovariance")):
    twist: Twist = field(default_factory=Twist)
    covariance: t.array[t.float64, 36] = field(default_factory=lambda: [0.0] * 36)


@dataclass
class Odometry(IdlStruct, typename=ros("nav_msgs", "Odometry")):
    header: Header = field(default_factory=Header)
    child_frame_id: str = ""
    pose: PoseWithCovariance = field(default_factory=PoseWithCovariance)
    twist: TwistWithCovariance = field(default_factory=TwistWithCovariance)


@dataclass
class Image(IdlStruct, typename=ros("sensor_msgs", "Image")):
    header: Header = field(default_factory=Header)
    height: t.uint32 = 0
    width: t.uint32 = 0
    encoding: str = ""
    is_bigendian: t.uint8 = 0
    step: t.uint32 = 0
    data: t.sequence[t.uint8] = field(default_factory=bytes)


@dataclass
class CompressedImage(IdlStruct, typename=ros("sensor_msgs", "CompressedImage")):
    header: Header = field(default_factory=Header)
    format: str = ""
    data: t.sequence[t.uint8] = field(default_factory=bytes)


@dataclass
class RegionOfInterest(IdlStruct, typename=ros("sensor_msgs", "RegionOfInterest")):
    x_offset: t.uint32 = 0
    y_offset: t.uint32 = 0
    height: t.uint32 = 0
    width: t.uint32 = 0
    do_rectify: bool = False


@dataclass
class CameraInfo(IdlStruct, typename=ros("sensor_msgs", "CameraInfo")):
    header: Header = field(default_factory=Header)
    height: t.uint32 = 0
    width: t.uint32 = 0
    distortion_model: str = ""
    d: t.sequence[t.float64] = field(default_factory=list)
    k: t.array[t.float64, 9] = field(default_factory=lambda: [0.0] * 9)
    r: t.array[t.float64, 9] = field(default_factory=lambda: [0.0] * 9)
    p: t.array[t.float64, 12] = field(default_factory=lambda: [0.0] * 12)
    binning_x: t.uint32 = 0
    binning_y: t.uint32 = 0
    roi: RegionOfInterest = field(default_factory=RegionOfInterest)


# ROS 2 writes plain CDR (XCDR1); say so, or Cyclone may pick XCDR2.
XCDR1 = Policy.DataRepresentation(use_cdrv0_representation=True)
RELIABLE = Qos(Policy.Reliability.Reliable(duration(milliseconds=100)),
               Policy.History.KeepLast(10), XCDR1)
BEST_EFFORT = Qos(Policy.Reliability.BestEffort, Policy.History.KeepLast(2), XCDR1)


def dds_topic(name):
    return "rt/" + name.strip("/")


def now_stamp():
    ns = time.time_ns()
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def valid(samples):
    """The samples that carry data: a writer that leaves (a drive that exits) is
    reported as an `InvalidSample`, which has no fields."""
    return [s for s in samples if type(s).__name__ != "InvalidSample"]


def emit(**fields):
    print(json.dumps(fields), flush=True)


stopping = False


def stop(*_):
    global stopping
    stopping = True


def run_base(a, dp):
    typ = TwistStamped if a.stamped else Twist
    reader = DataReader(dp, Topic(dp, dds_topic(a.cmd_vel), typ), qos=RELIABLE)
    odom_writer = DataWriter(dp, Topic(dp, dds_topic(a.odom), Odometry), qos=RELIABLE)
    x, y, th = a.x, a.y, a.theta
    v = w = 0.0
    period = 1.0 / a.odom_hz
    start = last = time.monotonic()
    next_odom = start
    emit(event="ready")
    while not stopping and time.monotonic() - start < a.seconds:
        for s in valid(reader.take(N=100)):
            tw = s.twist if a.stamped else s
            v, w = tw.linear.x, tw.angular.z
            extra = {"frame_id": s.header.frame_id, "stamp_ns": s.header.stamp.sec * 10**9 + s.header.stamp.nanosec,
                     "received_ns": time.time_ns()} if a.stamped else {}
            emit(event="cmd", t=time.monotonic() - start, v=v, w=w, **extra)
        now = time.monotonic()
        dt, last = now - last, now
        x += v * math.cos(th) * dt
        y += v * math.sin(th) * dt
        th += w * dt
        silent = a.odom_silent_after is not None and now - start > a.odom_silent_after
        nan = a.odom_nan_after is not None and now - start > a.odom_nan_after
        if now >= next_odom and not silent:
            next_odom += period
            o = Odometry(header=Header(stamp=now_stamp(), frame_id="odom"), child_frame_id="base_link")
            o.pose.pose.position = Point(x=math.nan if nan else x, y=y)
            o.pose.pose.orientation = Quaternion(z=math.sin(th / 2), w=math.cos(th / 2))
            o.twist.twist = Twist(linear=Vector3(x=v), angular=Vector3(z=w))
            odom_writer.write(o)
        time.sleep(0.002)
    # Commands still in flight when the drive went away.
    time.sleep(0.3)
    for s in valid(reader.take(N=100)):
        tw = s.twist if a.stamped else s
        emit(event="cmd", t=time.monotonic() - start, v=tw.linear.x, w=tw.angular.z)
    emit(event="end", x=x, y=y, theta=th)


def run_camera(a, dp):
    files = [open(f, "rb").read() for f in a.data]
    if a.compressed:
        topic = a.topic_override or a.image + "/compressed"
        writer = DataWriter(dp, Topic(dp, dds_topic(topic), CompressedImage), qos=BEST_EFFORT)
    else:
        topic = a.topic_override or a.image
        writer = DataWriter(dp, Topic(dp, dds_topic(topic), Image), qos=BEST_EFFORT)
    info_writer = DataWriter(dp, Topic(dp, dds_topic(a.camera_info), CameraInfo), qos=BEST_EFFORT)
    k = [a.fx, 0, a.cx, 0, a.fy, a.cy, 0, 0, 1]
    d = [float(v) for v in a.d.split(",")] if a.d else [0.0] * (8 if a.distortion_model == "rational_polynomial" else 5)
    info = CameraInfo(height=a.info_height or a.height, width=a.info_width or a.width,
                      distortion_model=a.distortion_model, d=d,
                      k=k, r=[1, 0, 0, 0, 1, 0, 0, 0, 1], p=[a.fx, 0, a.cx, 0, 0, a.fy, a.cy, 0, 0, 0, 1, 0])
    start = time.monotonic()
    sent = 0
    last_index = -1
    emit(event="ready")
    while not stopping and time.monotonic() - start < a.seconds:
        index = int((time.monotonic() - start) / a.seconds_per_file) % len(files)
        data = files[index]
        header = Header(stamp=now_stamp(), frame_id="camera_optical_frame")
        if a.stamp_offset_s:
            ns = time.time_ns() + int(a.stamp_offset_s * 1e9)
            header.stamp = Time(sec=ns // 10**9, nanosec=ns % 10**9)
        info.header = header
        info_writer.write(info)
        if a.compressed:
            writer.write(CompressedImage(header=header, format=a.format, data=data))
        else:
            channels = {"mono8": 1, "rgb8": 3, "bgr8": 3}.get(a.encoding, 3)
            writer.write(Image(header=header, height=a.height, width=a.width, encoding=a.encoding,
                               step=a.width * channels, data=data))
        if sent == 0 or index != last_index:
            emit(event="file", index=index)
        last_index = index
        sent += 1
        time.sleep(1.0 / a.rate_hz)
    emit(event="end", sent=sent)


def main():
    p = argparse.ArgumentParser()
    p.add_argument("mode", choices=["base", "camera"])
    p.add_argument("--domain", type=int, default=0)
    p.add_argument("--seconds", type=float, default=10.0)
    p.add_argument("--cmd-vel", default="/cmd_vel")
    p.add_argument("--odom", default="/odom")
    p.add_argument("--stamped", action="store_true")
    p.add_argument("--odom-hz", type=float, default=50.0)
    p.add_argument("--odom-silent-after", type=float)
    p.add_argument("--odom-nan-after", type=float, help="from then on, odometry's x is NaN")
    p.add_argument("--x", type=float, default=0.0)
    p.add_argument("--y", type=float, default=0.0)
    p.add_argument("--theta", type=float, default=0.0)
    p.add_argument("--image", default="/camera/image_raw")
    p.add_argument("--camera-info", default="/camera/camera_info")
    p.add_argument("--compressed", action="store_true")
    p.add_argument("--format", default="png")
    p.add_argument("--data", nargs="+", help="the images' bytes: encoded (--compressed) or raw pixels; cycled")
    p.add_argument("--seconds-per-file", type=float, default=1.0)
    p.add_argument("--topic-override", help="publish the images on exactly this topic (a topic of the wrong type)")
    p.add_argument("--d", help="CameraInfo's distortion coefficients, comma-separated")
    p.add_argument("--width", type=int, default=640)
    p.add_argument("--height", type=int, default=480)
    p.add_argument("--info-width", type=int, default=0)
    p.add_argument("--info-height", type=int, default=0)
    p.add_argument("--encoding", default="mono8")
    p.add_argument("--distortion-model", default="plumb_bob")
    p.add_argument("--fx", type=float, default=525.0)
    p.add_argument("--fy", type=float, default=525.0)
    p.add_argument("--cx", type=float, default=319.5)
    p.add_argument("--cy", type=float, default=239.5)
    p.add_argument("--rate-hz", type=float, default=30.0)
    p.add_argument("--stamp-offset-s", type=float, default=0.0)
    a = p.parse_args()
    signal.signal(signal.SIGTERM, stop)
    signal.signal(signal.SIGINT, stop)
    dp = DomainParticipant(a.domain)
    (run_base if a.mode == "base" else run_camera)(a, dp)


if __name__ == "__main__":
    main()
