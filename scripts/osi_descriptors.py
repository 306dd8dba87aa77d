#!/usr/bin/env python3
"""Writes the descriptor set of ASAM OSI's SensorView and GroundTruth (and every file they
import) from the official Python bindings, for `protoc --descriptor_set_in` to compile.

    python3 -m venv .venv-osi && .venv-osi/bin/pip install osi-python==3.8.0
    .venv-osi/bin/python scripts/osi_descriptors.py scenarios/osi/osi3-3.8.0.desc

The descriptors are OSI's own (the FileDescriptorProtos the bindings register); nothing of
OSI's schema is written by hand here. Prints the .proto names, in dependency order, that
scenarios/CMakeLists.txt compiles.
"""
import sys

from google.protobuf import descriptor_pb2
from osi3 import osi_groundtruth_pb2, osi_sensorview_pb2, osi_version_pb2


def closure(roots):
    order, seen = [], set()

    def visit(fd):
        if fd.name in seen:
            return
        seen.add(fd.name)
        for dep in fd.dependencies:
            visit(dep)
        order.append(fd)  # after everything it imports

    for r in roots:
        visit(r)
    return order


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    # google/protobuf/descriptor.proto (for OSI's version option) is left to the protoc and
    # libprotobuf of the build, which ship their own.
    files = [fd for fd in closure([osi_sensorview_pb2.DESCRIPTOR, osi_groundtruth_pb2.DESCRIPTOR])
             if not fd.name.startswith("google/protobuf/")]
    out = descriptor_pb2.FileDescriptorSet()
    for fd in files:
        fd.CopyToProto(out.file.add())
    version = osi_version_pb2.DESCRIPTOR.GetOptions().Extensions[osi_version_pb2.current_interface_version]
    tmp = sys.argv[1] + ".tmp"
    with open(tmp, "wb") as f:
        f.write(out.SerializeToString(deterministic=True))
    import os
    os.replace(tmp, sys.argv[1])
    print(f"OSI {version.version_major}.{version.version_minor}.{version.version_patch}: "
          f"{len(files)} files -> {sys.argv[1]}", file=sys.stderr)
    for fd in files:
        print(fd.name)


if __name__ == "__main__":
    main()
