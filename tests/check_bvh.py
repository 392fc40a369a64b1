"""Read rendered BVH files with the Python `bvh` package and compare each
with a reference skeleton the way Blender's BVH importer reads a file:
the hierarchy (joint names, parents, OFFSETs, CHANNELS and their order),
`Frames:` against the motion lines, `Frame Time:`, and every line's value
count against the channels.

Usage: check_bvh.py REFERENCE.bvh FILE.bvh ...
Prints JSON: {"<file>": {"frames": n, "frame_time": s, "problems": [...]}}.
Used by tests/gesture_model.rs.
"""
import json
import sys

from bvh import Bvh


def hierarchy(b):
    out = []
    for name in b.get_joints_names():
        parent = b.joint_parent(name)
        out.append(
            (
                name,
                parent.name[-1] if parent is not None else None,
                tuple(b.joint_offset(name)),
                tuple(b.joint_channels(name)),
            )
        )
    return out


ref = Bvh(open(sys.argv[1]).read())
want = hierarchy(ref)
channels = sum(len(j[3]) for j in want)
report = {}
for path in sys.argv[2:]:
    b = Bvh(open(path).read())
    problems = []
    if hierarchy(b) != want:
        problems.append("hierarchy differs from the reference")
    if len(b.frames) != b.nframes:
        problems.append(f"Frames: {b.nframes} but {len(b.frames)} motion lines")
    bad = [i for i, f in enumerate(b.frames) if len(f) != channels]
    if bad:
        problems.append(f"{len(bad)} lines without {channels} values (first: {bad[0]})")
    report[path] = {"frames": b.nframes, "frame_time": b.frame_time, "problems": problems}
print(json.dumps(report))
