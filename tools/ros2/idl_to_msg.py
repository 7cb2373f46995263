#!/usr/bin/env python3
"""Writes a ROS 2 interface package (cdcr_msgs) from idl/cdcr_msgs.idl: one .msg per struct, field for
field, so that `ros2 topic echo` decodes the samples a system started with CDCR_ROS2_NAMES=1 publishes.

The IDL is the source: the .msg files are generated (at build time, into the build tree), never edited.
The CDR bytes are the same as the IDL's (fields in order, the same types and fixed array sizes);
what ROS 2 cannot say is mapped and listed in the package's README:
  - field names are lower-cased (ROS 2 allows no capitals in them: p_WT_m becomes p_wt_m);
  - a multi-dimensional array becomes one array of the product (cov_pv[6][6] -> float64[36], row-major);
  - `char name[32]` (NUL-terminated text) becomes uint8[32];
  - @key has no counterpart (the four keyed topics, cdcr/cable_cmd among them, are not visible to ROS 2
    tools: docs/services.md);
  - the IDL's constants are not repeated (their names are in the IDL, which the package ships too).

Usage: idl_to_msg.py IDL OUT_DIR   (OUT_DIR/cdcr_msgs/{package.xml,CMakeLists.txt,README.md,msg/*.msg})
"""
import pathlib
import re
import sys

PRIMITIVES = {
    "double": "float64", "float": "float32", "unsigned long long": "uint64", "long long": "int64",
    "unsigned long": "uint32", "long": "int32", "unsigned short": "uint16", "short": "int16",
    "octet": "uint8", "char": "uint8", "boolean": "bool",
}


class IdlError(Exception):
    pass


def strip_comment(line):
    code, _, comment = line.partition("//")
    return code.strip(), comment.strip()


def evaluate(expr, constants):
    expr = expr.strip()
    if expr.isdigit():
        return int(expr)
    if expr in constants:
        return constants[expr]
    raise IdlError(f"array size '{expr}' is neither a number nor a constant")


def parse(text):
    """(constants, typedefs, structs): structs in order, each (name, [(type, name, dims, comment)])."""
    constants, typedefs, structs = {}, {}, []
    current = None
    for number, raw in enumerate(text.splitlines(), 1):
        code, comment = strip_comment(raw)
        if not code or code.startswith("module") or code.startswith("@final") or code == "};" or code.startswith("};"):
            if code.startswith("};") and current is not None:
                structs.append(current)
                current = None
            continue
        m = re.fullmatch(r"const\s+([\w ]+?)\s+(\w+)\s*=\s*(0x[0-9a-fA-F]+|\d+)\s*;", code)
        if m:
            constants[m.group(2)] = int(m.group(3), 0)
            continue
        m = re.fullmatch(r"typedef\s+([\w ]+?)\s+(\w+)((?:\[\w+\])+)\s*;", code)
        if m:
            dims = [evaluate(d, constants) for d in re.findall(r"\[(\w+)\]", m.group(3))]
            typedefs[m.group(2)] = (m.group(1), dims)
            continue
        m = re.fullmatch(r"struct\s+(\w+)\s*\{", code)
        if m:
            current = (m.group(1), [])
            continue
        m = re.fullmatch(r"(?:@key\s+)?([\w ]+?)\s+(\w+)((?:\[\w+\])*)\s*;", code)
        if m and current is not None:
            dims = [evaluate(d, constants) for d in re.findall(r"\[(\w+)\]", m.group(3))]
            current[1].append((m.group(1), m.group(2), dims, comment))
            continue
        raise IdlError(f"line {number}: not understood: {code}")
    return constants, typedefs, structs


def msg_type(idl_type, dims, typedefs, struct_names):
    while idl_type in typedefs:          # a typedef of an array: flattened below, so the order is moot
        base, tdims = typedefs[idl_type]
        idl_type, dims = base, tdims + dims
    if idl_type in PRIMITIVES:
        base = PRIMITIVES[idl_type]
    elif idl_type in struct_names:
        base = idl_type
    else:
        raise IdlError(f"type '{idl_type}' has no ROS 2 counterpart here")
    count = 1
    for d in dims:
        count *= d
    return base + (f"[{count}]" if dims else "")


def write_package(idl_path, out_dir):
    text = pathlib.Path(idl_path).read_text()
    _, typedefs, structs = parse(text)
    names = {name for name, _ in structs}
    package = pathlib.Path(out_dir) / "cdcr_msgs"
    (package / "msg").mkdir(parents=True, exist_ok=True)
    for stale in (package / "msg").glob("*.msg"):   # a struct removed from the IDL leaves no .msg behind
        stale.unlink()
    for name, fields in structs:
        lines = [f"# Generated from idl/cdcr_msgs.idl (struct cdcr::msg::{name}) by tools/ros2/idl_to_msg.py."]
        lowered = [field.lower() for _, field, _, _ in fields]
        if len(set(lowered)) != len(lowered):
            raise IdlError(f"struct {name}: two fields differ only in case, which ROS 2 names cannot")
        for idl_type, field, dims, comment in fields:
            line = f"{msg_type(idl_type, dims, typedefs, names)} {field.lower()}"
            if comment:
                line += f"  # {comment}"
            lines.append(line)
        (package / "msg" / f"{name}.msg").write_text("\n".join(lines) + "\n")
    msgs = " ".join(f'"msg/{name}.msg"' for name, _ in structs)
    (package / "CMakeLists.txt").write_text(f"""cmake_minimum_required(VERSION 3.8)
project(cdcr_msgs)
find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
rosidl_generate_interfaces(${{PROJECT_NAME}} {msgs})
ament_export_dependencies(rosidl_default_runtime)
ament_package()
""")
    (package / "package.xml").write_text("""<?xml version="1.0"?>
<package format="3">
  <name>cdcr_msgs</name>
  <version>0.1.0</version>
  <description>The cable-driven continuum robot's topics (generated from idl/cdcr_msgs.idl)</description>
  <maintainer email="cdcr@example.org">cdcr</maintainer>
  <license>Apache-2.0</license>
  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>
  <exec_depend>rosidl_default_runtime</exec_depend>
  <member_of_group>rosidl_interface_packages</member_of_group>
  <export><build_type>ament_cmake</build_type></export>
</package>
""")
    (package / "README.md").write_text(__doc__)
    return [name for name, _ in structs]


def main(argv):
    if len(argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    try:
        written = write_package(argv[1], argv[2])
    except (IdlError, OSError) as e:
        print(f"idl_to_msg: {argv[1]}: {e}", file=sys.stderr)
        return 1
    print(f"idl_to_msg: {len(written)} messages in {argv[2]}/cdcr_msgs")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
