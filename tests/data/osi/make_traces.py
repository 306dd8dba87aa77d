#!/usr/bin/env python3
"""Writes the OSI test traces with the official ASAM OSI Python bindings, the way OSI's own
trace-file example does (each message preceded by its 4-byte little-endian length):

    python3 -m venv .venv-osi && .venv-osi/bin/pip install osi-python==3.8.0
    .venv-osi/bin/python tests/data/osi/make_traces.py tests/data/osi

The values are chosen so that tests/unit/import_test.cpp can check each conversion against a
number worked out by hand (docs/formats.md, "ASAM OSI traces").
"""
import math
import os
import struct
import sys

from osi3.osi_groundtruth_pb2 import GroundTruth
from osi3.osi_object_pb2 import MovingObject
from osi3.osi_environment_pb2 import EnvironmentalConditions
from osi3.osi_sensorview_pb2 import SensorView
from osi3 import osi_version_pb2

LS = MovingObject.VehicleClassification.LightState


def version(v):
    cur = osi_version_pb2.DESCRIPTOR.GetOptions().Extensions[osi_version_pb2.current_interface_version]
    v.version_major, v.version_minor, v.version_patch = cur.version_major, cur.version_minor, cur.version_patch


def vehicle(o, oid, x, y, yaw, pitch=0.0, rear=None, head=None, high=None):
    o.id.value = oid
    o.type = MovingObject.TYPE_VEHICLE
    o.base.dimension.length, o.base.dimension.width, o.base.dimension.height = 4.6, 1.8, 1.45
    o.base.position.x, o.base.position.y, o.base.position.z = x, y, 0.725
    o.base.orientation.yaw, o.base.orientation.pitch, o.base.orientation.roll = yaw, pitch, 0.0
    if rear is not None:
        o.vehicle_attributes.bbcenter_to_rear.x, o.vehicle_attributes.bbcenter_to_rear.y, \
            o.vehicle_attributes.bbcenter_to_rear.z = rear
    if head is not None:
        o.vehicle_classification.light_state.head_light = head
    if high is not None:
        o.vehicle_classification.light_state.high_beam = high


def write(path, messages):
    with open(path + ".tmp", "wb") as f:
        for m in messages:
            b = m.SerializeToString()
            f.write(struct.pack("<L", len(b)))
            f.write(b)
    os.replace(path + ".tmp", path)
    print(path, len(messages), "messages", os.path.getsize(path), "bytes")


def night_sensorview(n=60, dt=0.05):
    out = []
    for i in range(n):
        sv = SensorView()
        t = 10.0 + i * dt
        sv.timestamp.seconds = int(t)
        sv.timestamp.nanos = int(round((t - int(t)) * 1e9))
        sv.host_vehicle_id.value = 1
        gt = sv.global_ground_truth
        if i == 0:  # static data only in the first message, as OSI allows
            version(sv.version)
            gt.host_vehicle_id.value = 1
            for lid, film, host in ((10, 0.5, True), (11, 2.0, False)):
                lane = gt.lane.add()
                lane.id.value = lid
                lane.classification.is_host_vehicle_lane = host
                lane.classification.road_condition.surface_water_film = film  # mm
        s = 20.0 * i * dt  # 20 m/s along yaw 0.3 rad
        vehicle(gt.moving_object.add(), 1, 100.0 + s * math.cos(0.3), 50.0 + s * math.sin(0.3), 0.3, 0.01,
                rear=(-1.35, 0.0, -0.3), head=LS.GENERIC_LIGHT_STATE_ON, high=LS.GENERIC_LIGHT_STATE_OFF)
        vehicle(gt.moving_object.add(), 2, 250.0 - s, 93.0, math.pi, head=LS.GENERIC_LIGHT_STATE_ON)
        ped = gt.moving_object.add()
        ped.id.value = 3
        ped.type = MovingObject.TYPE_PEDESTRIAN
        ped.base.position.x, ped.base.position.y, ped.base.position.z = 180.0, 80.0, 0.9
        ped.base.orientation.yaw = 0.0
        env = gt.environmental_conditions
        env.sun.azimuth = math.pi / 2  # OSI: west
        env.sun.elevation = -0.2
        env.fog = EnvironmentalConditions.FOG_THICK
        env.precipitation = EnvironmentalConditions.PRECIPITATION_MODERATE
        env.temperature = 283.15
        env.atmospheric_pressure = 101325.0
        out.append(sv)
    return out


def dusk_groundtruth(n=20, dt=0.1):
    out = []
    for i in range(n):
        gt = GroundTruth()
        version(gt.version)
        gt.timestamp.seconds = i // 10
        gt.timestamp.nanos = (i % 10) * 100000000
        gt.host_vehicle_id.value = 7
        vehicle(gt.moving_object.add(), 7, 3.0 * i, 0.0, 0.0, rear=(-1.4, 0.0, -0.3),
                head=LS.GENERIC_LIGHT_STATE_ON, high=LS.GENERIC_LIGHT_STATE_ON)
        env = gt.environmental_conditions
        env.unix_timestamp = 1797100000 + i // 10
        env.fog = EnvironmentalConditions.FOG_EXCELLENT_VISIBILITY
        env.precipitation = EnvironmentalConditions.PRECIPITATION_NONE
        out.append(gt)
    return out


if __name__ == "__main__":
    d = sys.argv[1] if len(sys.argv) > 1 else "."
    write(os.path.join(d, "20261213T000000Z_sv_380_6302_60_night-oncoming.osi"), night_sensorview())
    write(os.path.join(d, "20261213T000000Z_gt_380_6302_20_dusk.osi"), dusk_groundtruth())
