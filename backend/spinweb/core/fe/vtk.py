"""FE snapshots as a VTK time series for ParaView (docs/fe.md, "Snapshots for ParaView").

One VTK XML unstructured grid (``.vtu``, written by meshio: binary, zlib-compressed) per
snapshot, with the nodes at the snapshot's positions and one two-node ``line`` cell per
cable, and a ParaView collection (``.pvd``) that lists them with their times. Open the
``.pvd`` in ParaView; the time slider steps through the snapshots.

The fields (:data:`NODE_FIELDS`, :data:`ELEMENT_FIELDS`) are computed from what a result
stores (:class:`~spinweb.core.fe.results.Snapshots`): positions, the contact state and the
elastic tension of each snapshot, the rest geometry, the rest lengths and the axial
stiffness. Velocities are not stored (they would double the snapshots' size), so the nodes
carry their displacement from the rest state turned with the hub instead.

The input is a result as JSON data (``FEResult.to_data()``, the ``-o`` file of
``spinweb fe``, or the stored result of an ``fe`` job), so the CLI and the REST API write the
same files from the same numbers. Results stored before these fields existed give the
positions, the connectivity and whatever fields they allow.
"""

from __future__ import annotations

import io
import math
import tempfile
import zipfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any
from xml.etree import ElementTree

import numpy as np

from ..errors import InvalidInput
from .mesh import FREE, TIED

TAUT_STRAIN = 1e-12  # a cable is taut above this strain (as the kernel counts taut_fraction)

#: Node fields: name -> (unit, meaning).
NODE_FIELDS: dict[str, tuple[str, str]] = {
    "displacement": (
        "m",
        "x - R_z(hub_angle) X_rest: the node's offset from where the rest state (the flat "
        "web, or the straight radial arms) turned with the hub would put it",
    ),
    "contact_state": (
        "1",
        "0 free, 1 in contact with the hub (moving with it), 2 tied to the hub, "
        "3 slipping on the hub, 4 gripped by friction",
    ),
    "attached": ("1", "1 on the hub (contact_state > 0), 0 free"),
}

#: Element (cell) fields: name -> (unit, meaning).
ELEMENT_FIELDS: dict[str, tuple[str, str]] = {
    "tension": (
        "N",
        "elastic tension N = EA max(strain, 0) (cables carry no compression; the damping "
        "force is not included)",
    ),
    "strain": (
        "1",
        "l / l0 - 1: N / EA where taut (float32 digits); where slack, from the snapshot's "
        "positions (rounded to 0.1 mm) and at most 0",
    ),
    "taut": ("1", "1 where the strain exceeds 1e-12 (as taut_fraction counts), else 0"),
    "internal": (
        "1",
        "1 for cables with both ends tied at that time (part of the rigid hub; while a "
        "two_step web is held, also the held arms' roots)",
    ),
    "rest_length": ("m", "unstressed length l0"),
    "axial_stiffness": ("N", "EA, Young's modulus times the cross-section"),
}


def _array(data: Mapping[str, Any], key: str, dtype: Any, shape: tuple[int, ...]) -> np.ndarray:
    """``data[key]`` as an array of ``shape`` (-1: any), or an empty one when absent."""
    value = data.get(key)
    if value is None:
        return np.zeros((0,) * len(shape), dtype=dtype)
    a = np.asarray(value, dtype=dtype)
    if a.size == 0:
        return np.zeros((0,) * len(shape), dtype=dtype)
    if a.ndim != len(shape) or any(s >= 0 and s != n for s, n in zip(shape, a.shape, strict=True)):
        raise InvalidInput(f"snapshots.{key}", f"has shape {a.shape}, expected {shape}")
    return a


def frames(result: Mapping[str, Any]) -> list[dict[str, Any]]:
    """Each snapshot of ``result`` (FE result data) as ``{"time", "points", "cells",
    "point_data", "cell_data"}``, the fields of :data:`NODE_FIELDS` and
    :data:`ELEMENT_FIELDS` that its data allow. :class:`InvalidInput` (field
    ``snapshots``) if it has none."""
    snaps = result.get("snapshots")
    if not isinstance(snaps, Mapping):
        raise InvalidInput("snapshots", "the result has no snapshots (not an FE result?)")
    times = _array(snaps, "times", np.float64, (-1,))
    if times.shape[0] == 0:
        raise InvalidInput("snapshots", "the result has no snapshots (snapshots = 0?)")
    k = times.shape[0]
    pos = _array(snaps, "positions", np.float64, (k, -1, 3))
    P = pos.shape[1]
    elements = _array(snaps, "elements", np.int64, (-1, 2))
    E = elements.shape[0]
    flags = _array(snaps, "flags", np.int64, (k, P))
    tension = _array(snaps, "tension", np.float64, (k, E))
    rest = _array(snaps, "rest_positions", np.float64, (P, 3))
    l0 = _array(snaps, "rest_length", np.float64, (E,))
    ea = _array(snaps, "axial_stiffness", np.float64, (E,))
    hub_angle = _hub_angles(result, times)
    out = []
    for i in range(k):
        x = pos[i]
        point_data: dict[str, np.ndarray] = {}
        cell_data: dict[str, np.ndarray] = {}
        if rest.shape[0] and hub_angle is not None:
            c, s = math.cos(hub_angle[i]), math.sin(hub_angle[i])
            turned = np.column_stack(
                [c * rest[:, 0] - s * rest[:, 1], s * rest[:, 0] + c * rest[:, 1], rest[:, 2]]
            )
            point_data["displacement"] = x - turned
        if flags.shape[0]:
            point_data["contact_state"] = flags[i].astype(np.int8)
            point_data["attached"] = (flags[i] != FREE).astype(np.int8)
            internal = (flags[i][elements[:, 0]] == TIED) & (flags[i][elements[:, 1]] == TIED)
            cell_data["internal"] = internal.astype(np.int8)
        if tension.shape[0] and l0.shape[0] and ea.shape[0]:
            d = x[elements[:, 1]] - x[elements[:, 0]]
            geometric = np.sqrt(np.einsum("ij,ij->i", d, d)) / l0 - 1.0
            strain = np.where(tension[i] > 0.0, tension[i] / ea, np.minimum(geometric, 0.0))
            cell_data["tension"] = tension[i]
            cell_data["strain"] = strain
            cell_data["taut"] = (strain > TAUT_STRAIN).astype(np.int8)
        if l0.shape[0]:
            cell_data["rest_length"] = l0
        if ea.shape[0]:
            cell_data["axial_stiffness"] = ea
        out.append(
            {
                "time": float(times[i]),
                "points": x,
                "cells": elements,
                "point_data": point_data,
                "cell_data": cell_data,
            }
        )
    return out


def _hub_angles(result: Mapping[str, Any], times: np.ndarray) -> np.ndarray | None:
    """The series ``hub_angle`` [rad] at the snapshot times (they are sample times)."""
    t = result.get("t")
    angle = result.get("hub_angle")
    if t is None or angle is None:
        return None
    t_arr = np.asarray(t, dtype=np.float64)
    a_arr = np.asarray(angle, dtype=np.float64)
    if t_arr.shape != a_arr.shape or t_arr.size == 0:
        return None
    idx = np.clip(np.searchsorted(t_arr, times), 0, t_arr.size - 1)
    below = np.clip(idx - 1, 0, t_arr.size - 1)
    nearer = np.where(np.abs(t_arr[below] - times) < np.abs(t_arr[idx] - times), below, idx)
    return np.asarray(a_arr[nearer])


def write_vtk(result: Mapping[str, Any], directory: str | Path, name: str = "fe") -> Path:
    """Write ``NAME_0000.vtu``, ... (one per snapshot) and ``NAME.pvd`` into ``directory``
    (created if needed); returns the ``.pvd`` path. ``result``: FE result data."""
    import meshio  # a second to import: only when files are written

    folder = Path(directory)
    folder.mkdir(parents=True, exist_ok=True)
    collection = ElementTree.Element(
        "VTKFile", {"type": "Collection", "version": "0.1", "byte_order": "LittleEndian"}
    )
    datasets = ElementTree.SubElement(collection, "Collection")
    for i, frame in enumerate(frames(result)):
        file = f"{name}_{i:04d}.vtu"
        mesh = meshio.Mesh(
            frame["points"],
            [("line", frame["cells"])],
            point_data=frame["point_data"],
            cell_data={key: [value] for key, value in frame["cell_data"].items()},
        )
        meshio.write(folder / file, mesh, file_format="vtu")
        ElementTree.SubElement(
            datasets,
            "DataSet",
            {"timestep": repr(frame["time"]), "group": "", "part": "0", "file": file},
        )
    pvd = folder / f"{name}.pvd"
    ElementTree.indent(collection)
    ElementTree.ElementTree(collection).write(pvd, encoding="utf-8", xml_declaration=True)
    return pvd


def vtk_zip(result: Mapping[str, Any], name: str = "fe") -> bytes:
    """The files of :func:`write_vtk` as a zip archive (in a folder ``NAME/``)."""
    buffer = io.BytesIO()
    with tempfile.TemporaryDirectory() as tmp:
        write_vtk(result, tmp, name)
        with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as archive:
            for path in sorted(Path(tmp).iterdir()):
                archive.write(path, f"{name}/{path.name}")
    return buffer.getvalue()
