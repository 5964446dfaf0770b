"""A robot description (URDF) made ready for exploration, without Drake.

:func:`prepare_urdf` reads a URDF file and writes the text Drake then
parses, each change reported in one line (``PreparedArm.notes``):

- only the subtree below ``base_link`` is kept (Drake welds that link to
  the world), and every joint not on the chain from ``base_link`` to
  ``tip_link`` becomes ``fixed`` at its zero position (fingers, a
  gripper);
- every ``<collision>`` is dropped: the probe, added by the arm loader, is
  the only geometry that touches anything;
- every ``<transmission>`` is dropped: the loader adds one actuator per
  chain joint, with the effort limit the file states;
- visual meshes Drake cannot show are converted: an STL to an OBJ with
  libigl (cached); a mesh Drake cannot read (COLLADA, or a missing file) is
  replaced by the link's collision mesh, converted the same way, or by its
  collision boxes, cylinders and spheres, or dropped when it has none;
- an inertia whose principal moments break the triangle inequality (Drake
  warns and its contact solver may misbehave) has its two smaller moments
  raised to meet it; a link with a negative mass is refused.

Package URLs (``package://NAME/...``) resolve through ``packages``, a map
from package name to folder; :func:`installed_packages` gives the installed
description packages (``example-robot-data``).
"""

from __future__ import annotations

import dataclasses as dc
import hashlib
import importlib.metadata
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

__all__ = [
    "DescriptionError",
    "PreparedArm",
    "installed_packages",
    "prepare_robot",
    "prepare_urdf",
    "resolve_url",
]

MOVABLE = ("revolute", "continuous", "prismatic")
MIN_CHAIN_JOINTS = 3


class DescriptionError(ValueError):
    """A description that cannot be used, named by its scenario field."""


@dc.dataclass(frozen=True)
class PreparedArm:
    """The URDF text for Drake and what was read from the file."""

    urdf: str
    # The movable joints from base_link to tip_link, in that order.
    chain: tuple[str, ...]
    # Effort limit [N m or N] of each chain joint, from the file.
    effort_limits: tuple[float, ...]
    # One line for each change made to the file.
    notes: tuple[str, ...]


def installed_packages() -> dict[str, Path]:
    """Robot description packages installed with pip: ``example-robot-data``
    (its URLs read ``package://example-robot-data/...``)."""
    packages = {}
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        return packages
    share = Path(dist.locate_file("cmeel.prefix/share/example-robot-data"))
    if share.is_dir():
        packages["example-robot-data"] = share
    return packages


def resolve_url(url: str, packages: dict[str, Path], base_dir: Path) -> Path:
    """The file a model URL or path names (``package://``, ``file://``, a
    path relative to ``base_dir``). Raises DescriptionError naming it."""
    text = str(url)
    if text.startswith("package://"):
        name, _, rest = text.removeprefix("package://").partition("/")
        if name not in packages:
            known = ", ".join(sorted(packages)) or "none installed"
            raise DescriptionError(
                f"unknown package '{name}' in {text} (known: {known}; "
                "example-robot-data comes with `pip install -e '.[robots]'`)"
            )
        return packages[name] / rest
    if text.startswith("file://"):
        return Path(text.removeprefix("file://"))
    path = Path(text)
    return path if path.is_absolute() else base_dir / path


def _subtree(links: set[str], joints: list[ET.Element], root: str) -> set[str]:
    children: dict[str, list[str]] = {}
    for joint in joints:
        parent = joint.find("parent").get("link")
        children.setdefault(parent, []).append(joint.find("child").get("link"))
    keep, todo = set(), [root]
    while todo:
        link = todo.pop()
        keep.add(link)
        todo.extend(children.get(link, []))
    return keep & links


def _chain(joints: list[ET.Element], base: str, tip: str) -> list[ET.Element]:
    """The joints from ``base`` down to ``tip`` (all types), base first;
    ``tip`` must lie in ``base``'s subtree."""
    parent_joint = {j.find("child").get("link"): j for j in joints}
    chain, link = [], tip
    while link != base:
        chain.append(parent_joint[link])
        link = chain[-1].find("parent").get("link")
    return chain[::-1]


def _fixed_inertia(link: ET.Element, notes: list[str]) -> None:
    inertial = link.find("inertial")
    if inertial is None:
        return
    mass = inertial.find("mass")
    if mass is not None and float(mass.get("value", "0")) < 0.0:
        raise DescriptionError(
            f"robot.model: link '{link.get('name')}' has a negative mass"
        )
    node = inertial.find("inertia")
    if node is None:
        return
    keys = ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")
    ixx, iyy, izz, ixy, ixz, iyz = (float(node.get(k, "0")) for k in keys)
    inertia = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    moments, axes = np.linalg.eigh(inertia)
    tol = 1e-12 * max(1e-12, float(np.max(np.abs(moments))))
    if moments[0] > -tol and moments[0] + moments[1] >= moments[2] - tol:
        return
    # Raise the two smaller moments to meet I1 + I2 >= I3, keeping the axes.
    low = max(0.0, float(moments[0]))
    shift = max(0.0, 0.5 * (moments[2] - low - moments[1])) * (1 + 1e-9)
    fixed = np.array([low + shift, moments[1] + shift, moments[2]])
    new = axes @ np.diag(fixed) @ axes.T
    for key, value in zip(
        keys,
        (new[0, 0], new[1, 1], new[2, 2], new[0, 1], new[0, 2], new[1, 2]),
        strict=True,
    ):
        node.set(key, f"{value:.12g}")
    notes.append(
        f"link '{link.get('name')}': principal moments {np.round(moments, 6).tolist()} "
        f"broke the triangle inequality; the two smaller raised by {shift:.3g}"
    )


def _obj_copy(source: Path, cache_dir: Path) -> Path:
    """``source`` (STL or OBJ) as an OBJ in ``cache_dir`` (libigl), reused
    when the same file was converted before."""
    import igl

    digest = hashlib.sha1(str(source.resolve()).encode()).hexdigest()[:10]
    target = cache_dir / f"{source.stem}_{digest}.obj"
    if not target.exists():
        V, F = igl.read_triangle_mesh(str(source))
        cache_dir.mkdir(parents=True, exist_ok=True)
        tmp = target.with_suffix(".tmp.obj")
        igl.writeOBJ(str(tmp), V, F)
        tmp.replace(target)
    return target


PRIMITIVES = ("box", "cylinder", "sphere")


def _visuals(link, collisions, packages, base_dir, cache_dir, counts) -> None:
    """Makes the link's visuals ones Drake shows (the module docstring);
    ``collisions`` are the link's ``<collision>`` elements, already removed
    from it."""
    collision_meshes = [
        resolve_url(m.get("filename", ""), packages, base_dir)
        for m in (c.find("geometry/mesh") for c in collisions)
        if m is not None
    ]
    primitives = [
        c
        for c in collisions
        if any(c.find(f"geometry/{kind}") is not None for kind in PRIMITIVES)
    ]
    for visual in list(link.findall("visual")):
        mesh = visual.find("geometry/mesh")
        if mesh is None:
            continue
        source = resolve_url(mesh.get("filename", ""), packages, base_dir)
        suffix = source.suffix.lower()
        if source.is_file() and suffix == ".obj":
            mesh.set("filename", source.resolve().as_uri())
            continue
        if source.is_file() and suffix == ".stl":
            mesh.set("filename", _obj_copy(source, cache_dir).resolve().as_uri())
            counts["converted"] += 1
            continue
        fallback = next(
            (
                p
                for p in collision_meshes
                if p.is_file() and p.suffix.lower() in (".stl", ".obj")
            ),
            None,
        )
        if fallback is None:
            link.remove(visual)
            if primitives:  # the collision boxes, cylinders and spheres
                for collision in primitives:
                    shown = ET.SubElement(link, "visual")
                    shown.extend(list(collision))
                counts["primitives"] += 1
            else:
                counts["dropped"] += 1
            continue
        mesh.set("filename", _obj_copy(fallback, cache_dir).resolve().as_uri())
        counts["replaced"] += 1


def prepare_robot(robot, base_dir: Path, cache_dir: Path | None):
    """(the model's path, :func:`prepare_urdf` of it) for a scenario's
    ``robot`` section (kind "arm"), its model resolved against the installed
    description packages and ``base_dir``."""
    packages = installed_packages()
    path = resolve_url(robot.model, packages, Path(base_dir))
    prepared = prepare_urdf(
        path,
        base_link=robot.base_link,
        tip_link=robot.tip_link,
        joints=robot.joints,
        packages=packages,
        cache_dir=cache_dir,
    )
    return path, prepared


def prepare_urdf(
    path: Path,
    *,
    base_link: str,
    tip_link: str,
    joints: list[str] | None = None,
    packages: dict[str, Path],
    cache_dir: Path | None,
) -> PreparedArm:
    """Reads the URDF at ``path`` and prepares it (the module docstring).

    ``joints`` (optional) names the controlled joints; by default every
    movable joint of the chain. With ``cache_dir`` None the visual meshes
    are left as they are (a check of the description only). Raises
    DescriptionError with one line naming the scenario field at fault.
    """
    path = Path(path)
    if not path.is_file():
        raise DescriptionError(f"robot.model: file not found: {path}")
    if path.suffix.lower() != ".urdf":
        raise DescriptionError(
            f"robot.model: {path.name} is not a .urdf file (SDFormat models: "
            "docs/architecture.md, 'Adding a robot')"
        )
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as e:
        raise DescriptionError(
            f"robot.model: {path.name} is not valid XML ({e})"
        ) from None
    links = {link.get("name"): link for link in root.findall("link")}
    all_joints = root.findall("joint")
    for field, name in (("base_link", base_link), ("tip_link", tip_link)):
        if name not in links:
            raise DescriptionError(
                f"robot.{field} '{name}' is not a link of {path.name}"
            )
    keep = _subtree(set(links), all_joints, base_link)
    if tip_link not in keep:
        raise DescriptionError(
            f"robot.tip_link '{tip_link}' is not downstream of robot.base_link "
            f"'{base_link}'"
        )
    notes: list[str] = []
    dropped = sorted(set(links) - keep)
    for name in dropped:
        root.remove(links[name])

    def inside(joint) -> bool:
        return (
            joint.find("child").get("link") in keep
            and joint.find("parent").get("link") in keep
        )

    for joint in all_joints:
        if not inside(joint):
            root.remove(joint)
    if dropped:
        more = ", ..." if len(dropped) > 4 else ""
        notes.append(
            f"kept the links below robot.base_link '{base_link}'; dropped "
            f"{len(dropped)} ({', '.join(dropped[:4])}{more})"
        )
    kept_joints = [j for j in all_joints if inside(j)]
    chain = [
        j for j in _chain(kept_joints, base_link, tip_link) if j.get("type") in MOVABLE
    ]
    names = [j.get("name") for j in chain]
    if joints is not None:
        unknown = [n for n in joints if n not in names]
        if unknown:
            raise DescriptionError(
                f"robot.joints {unknown} are not movable joints between "
                f"robot.base_link '{base_link}' and robot.tip_link '{tip_link}'"
            )
        chain = [j for j in chain if j.get("name") in joints]
        names = [j.get("name") for j in chain]
    if len(chain) < MIN_CHAIN_JOINTS:
        raise DescriptionError(
            f"the chain from robot.base_link '{base_link}' to robot.tip_link "
            f"'{tip_link}' has {len(chain)} movable joint(s); at least "
            f"{MIN_CHAIN_JOINTS} are needed"
        )
    welded = [
        j.get("name")
        for j in kept_joints
        if j.get("name") not in names and j.get("type") != "fixed"
    ]
    for joint in kept_joints:
        if joint.get("name") in welded:
            joint.set("type", "fixed")
            for tag in ("limit", "axis", "mimic", "dynamics", "safety_controller"):
                for node in joint.findall(tag):
                    joint.remove(node)
    if welded:
        notes.append(
            f"welded {len(welded)} joint(s) off the chain at zero: {', '.join(welded)}"
        )
    efforts = []
    for joint in chain:
        limit = joint.find("limit")
        effort = 0.0 if limit is None else float(limit.get("effort", "0"))
        if not effort > 0.0:
            raise DescriptionError(
                f"robot.model: joint '{joint.get('name')}' states no effort limit "
                "(<limit effort=...>), which its actuator needs"
            )
        efforts.append(effort)
    # Tags Drake ignores with a warning each (ROS controller settings).
    for joint in root.findall("joint"):
        for node in joint.findall("safety_controller"):
            joint.remove(node)
    for node in root.findall("gazebo"):
        root.remove(node)
    transmissions = root.findall("transmission")
    for node in transmissions:
        root.remove(node)
    if transmissions:
        notes.append(
            f"dropped {len(transmissions)} <transmission> element(s): one actuator "
            "per chain joint instead, with the file's effort limits"
        )
    counts = {"converted": 0, "replaced": 0, "primitives": 0, "dropped": 0}
    n_collisions = 0
    for link in root.findall("link"):
        collisions = link.findall("collision")
        for node in collisions:
            link.remove(node)
        n_collisions += len(collisions)
        if cache_dir is not None:
            _visuals(link, collisions, packages, path.parent, Path(cache_dir), counts)
        _fixed_inertia(link, notes)
    if n_collisions:
        notes.append(
            f"dropped the robot's {n_collisions} collision geometries: only the "
            "probe touches"
        )
    if any(counts.values()):
        notes.append(
            f"visual meshes: {counts['converted']} STL converted to OBJ, "
            f"{counts['replaced']} that Drake cannot read replaced by the link's "
            f"collision mesh, {counts['primitives']} by its collision shapes, "
            f"{counts['dropped']} dropped"
        )
    return PreparedArm(
        urdf=ET.tostring(root, encoding="unicode"),
        chain=tuple(names),
        effort_limits=tuple(efforts),
        notes=tuple(notes),
    )
