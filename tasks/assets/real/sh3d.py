"""The Sweet Home 3D furniture source: the installed libraries, their catalogs and their meshes.

Debian ``sweethome3d-furniture`` installs ``/usr/share/sweethome3d/furniture/*.sh3f``, zip
libraries of OBJ + MTL + textures. Models are Y-up in arbitrary units; each library's
``PluginFurnitureCatalog.properties`` gives per model its width (x), height (y) and depth (z)
in cm, an optional ``modelRotation`` (9 numbers, row-major, applied as ``v' = R v`` before
sizing) and often ``dropOnTopElevation`` (where things rest on it). A Sweet Home 3D model's
front faces the viewer, +z in its frame; :data:`SH3D_TO_ZUP` turns it to the receptacle frame.
"""

from __future__ import annotations

import io
import posixpath
import re
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

from .fitting import affine

__all__ = ["LIBRARY_ORDER", "SH3D_FURNITURE_DIR", "SH3D_LIBRARIES", "SH3D_TO_ZUP", "Sh3dModel",
           "load_sh3d_meshes", "read_sh3d_catalog"]

SH3D_FURNITURE_DIR = Path("/usr/share/sweethome3d/furniture")

# Sweet Home 3D (x, y, z), Y-up, front +z  ->  ours (x, -z, y), Z-up, front -y. det = +1.
SH3D_TO_ZUP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])

# library file stem -> (SPDX-style licence, copyright holder), from
# /usr/share/doc/sweethome3d-furniture/copyright
SH3D_LIBRARIES: dict[str, tuple[str, str]] = {
    "BlendSwap-CC-0": ("CC0-1.0", "Emmanuel Puybaret / eTeks and the Blend Swap contributors"),
    "BlendSwap-CC-BY": ("CC-BY-3.0", "The Blend Swap contributors"),
    "KatorLegaz": ("CC-BY-3.0-US", "Andrew Kator & Jennifer Legaz"),
    "Scopia": ("CC-BY-3.0", "Scopia Visual Interfaces Systems, s.l."),
    "Reallusion": ("CC-BY-3.0-US", "Reallusion"),
}
# Preference when matching by name: public domain first.
LIBRARY_ORDER = ("BlendSwap-CC-0", "BlendSwap-CC-BY", "KatorLegaz", "Scopia")


@dataclass(frozen=True)
class Sh3dModel:
    """One entry of a Sweet Home 3D furniture library catalog (sizes in cm as in the catalog)."""

    library: str
    model_id: str
    name: str
    category: str
    model_path: str
    width_cm: float
    depth_cm: float
    height_cm: float
    rotation: tuple[float, ...] | None
    drop_on_top_cm: float | None
    creator: str

    @property
    def licence(self) -> str:
        return SH3D_LIBRARIES.get(self.library, ("unknown", ""))[0]

    def oriented_size_m(self) -> tuple[float, float, float]:
        """Catalog (width, depth, height) in metres: the model's x, -z and y extents."""
        return (self.width_cm / 100, self.depth_cm / 100, self.height_cm / 100)


_ESCAPE = re.compile(r"\\(u[0-9a-fA-F]{4}|.)")


def _unescape(value: str) -> str:
    def sub(m: re.Match) -> str:
        s = m.group(1)
        if s[0] == "u" and len(s) == 5:
            return chr(int(s[1:], 16))
        return {"n": "\n", "t": "\t", "r": "\r", "f": "\f"}.get(s, s)
    return _ESCAPE.sub(sub, value)


def _parse_properties(text: str) -> dict[str, str]:
    """Java ``.properties``: comments, ``\\`` continuation lines, ``=``/``:`` separators."""
    out: dict[str, str] = {}
    lines = text.splitlines()
    i = 0
    while i < len(lines):
        line = lines[i].lstrip()
        i += 1
        if not line or line[0] in "#!":
            continue
        while line.endswith("\\") and not line.endswith("\\\\") and i < len(lines):
            line = line[:-1] + lines[i].lstrip()
            i += 1
        m = re.match(r"((?:\\.|[^=:\s\\])+)\s*[=:\s]\s*(.*)$", line)
        if m is None:
            out[_unescape(line)] = ""
        else:
            out[_unescape(m.group(1))] = _unescape(m.group(2))
    return out


def read_sh3d_catalog(path: Path) -> dict[str, Sh3dModel]:
    """Read the furniture of one ``.sh3f`` library, keyed by catalog id (doors/windows left out)."""
    library = Path(path).stem
    with zipfile.ZipFile(path) as z:
        props = _parse_properties(z.read("PluginFurnitureCatalog.properties").decode("latin-1"))
    entries: dict[int, dict[str, str]] = {}
    for key, value in props.items():
        field, sep, index = key.rpartition("#")
        if sep and index.isdigit():
            entries.setdefault(int(index), {})[field] = value
    models: dict[str, Sh3dModel] = {}
    for index in sorted(entries):
        e = entries[index]
        if e.get("doorOrWindow", "false") == "true" or "model" not in e or "id" not in e:
            continue
        try:
            rot = tuple(float(v) for v in e["modelRotation"].split()) if "modelRotation" in e else None
            if rot is not None and len(rot) != 9:
                raise ValueError(f"modelRotation needs 9 numbers, got {len(rot)}")
            drop = float(e["dropOnTopElevation"]) if "dropOnTopElevation" in e else None
            models[e["id"]] = Sh3dModel(
                library=library, model_id=e["id"], name=e.get("name", ""),
                category=e.get("category", ""), model_path=e["model"].lstrip("/"),
                width_cm=float(e["width"]), depth_cm=float(e["depth"]), height_cm=float(e["height"]),
                rotation=rot, drop_on_top_cm=drop, creator=e.get("creator", ""))
        except (KeyError, ValueError) as err:
            raise ValueError(f"{path}: catalog entry #{index} ({e.get('id', '?')}): bad or missing "
                             f"field: {err}") from None
    return models


class ZipResolver(trimesh.resolvers.Resolver):
    """Resolve MTL and texture names relative to a folder inside a zip (case-insensitive)."""

    def __init__(self, archive: zipfile.ZipFile, folder: str):
        self.archive = archive
        self.folder = folder
        self._names = {n.lower(): n for n in archive.namelist()}

    def get(self, name: str) -> bytes:
        rel = posixpath.normpath(posixpath.join(self.folder, str(name).replace("\\", "/")))
        key = self._names.get(rel.lower())
        if key is None:
            raise FileNotFoundError(f"{self.archive.filename}: {rel}")
        return self.archive.read(key)

    def keys(self):
        prefix = self.folder.rstrip("/") + "/"
        return [n[len(prefix):] for n in self.archive.namelist() if n.startswith(prefix)]

    def namespaced(self, namespace: str) -> ZipResolver:
        return ZipResolver(self.archive, posixpath.join(self.folder, namespace))

    def write(self, name: str, data) -> None:
        raise OSError("the furniture libraries are read-only")


def scene_meshes(scene: trimesh.Scene | trimesh.Trimesh) -> list[trimesh.Trimesh]:
    if isinstance(scene, trimesh.Trimesh):
        return [scene]
    meshes = []
    for node in scene.graph.nodes_geometry:
        transform, name = scene.graph[node]
        geom = scene.geometry[name]
        if isinstance(geom, trimesh.Trimesh) and len(geom.faces):
            mesh = geom.copy()
            mesh.apply_transform(transform)
            meshes.append(mesh)
    return meshes


def load_sh3d_meshes(path: Path, model: Sh3dModel) -> list[trimesh.Trimesh]:
    """A model's meshes (with materials) from its library file ``path``, transformed by its
    ``modelRotation`` (still Y-up)."""
    with zipfile.ZipFile(path) as z:
        try:
            data = z.read(model.model_path)
        except KeyError:
            raise FileNotFoundError(f"{path}: {model.model_path} (model of {model.model_id})") from None
        loaded = trimesh.load(io.BytesIO(data), file_type="obj",
                              resolver=ZipResolver(z, posixpath.dirname(model.model_path)))
        meshes = scene_meshes(loaded)
    if not meshes:
        raise ValueError(f"{path}: {model.model_path} has no triangles")
    if model.rotation is not None:
        rot = affine(np.array(model.rotation).reshape(3, 3), np.zeros(3))
        for m in meshes:
            m.apply_transform(rot)
    return meshes
