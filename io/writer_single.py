"""The `single` snapshot layout: one plain file, written by the only rank (serial runs)."""
from __future__ import annotations

import uuid
from pathlib import Path

import numpy as np

from mpisph.solver.particles import Particles

from .atomic import h5_image, prepare_out_dir, publish, remove, tmp_name
from .snapshot_format import LAYOUT_GROUP, describe, put_header, snapshot_name


def write_single(out_dir: Path, index: int, p: Particles, attrs: dict, json_keys: list[str]) -> Path:
    """Write the owned rows of `p` as snapshot `index` in `out_dir`, built in memory and published by one atomic
    rename (`mpisph.io.atomic.publish`: a full disk raises NoSpaceError, with the MB needed and free)."""
    token = uuid.uuid4().hex
    prepare_out_dir(out_dir, index, drop_old=False)
    final = out_dir / snapshot_name(index)
    tmp = out_dir / tmp_name(final.name, token)
    n = p.n_local

    def build(f):
        put_header(f, index, p.dim, p.names, n, "single", token, attrs, json_keys)
        for k in p.names:
            describe(f.create_dataset(k, data=np.ascontiguousarray(p.arrays[k][:n])), k)
        f.create_group(LAYOUT_GROUP).create_dataset("rank_counts", data=np.array([n], dtype=np.int64))
        f.attrs["complete"] = 1

    image = h5_image(build, str(tmp), sum(p.arrays[k][:n].nbytes for k in p.names))
    publish(image, tmp, final, f"snapshot {index}")
    del image
    remove(out_dir / final.name.replace(".h5", ".d"))  # a folder left by an older parallel write of this index
    return final
