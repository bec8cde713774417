"""LIBERO's predicates evaluated natively on plain mujoco, on replayed states.

`Replay` binds a scene's names to a compiled model (LIBERO's naming: body ``<n>_main``, region
sites named by their full key, articulation joints under the entity) and evaluates atoms with
LIBERO's exact formulas (see the shared LIBERO_SEMANTICS notes, §2): point-in-box tests on body
origins, contacts between entities' group-0 geoms, joint thresholds per class. Setting a state
runs only ``mj_kinematics`` and ``mj_collision``: no robosuite, no LIBERO import.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from enum import IntEnum
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from aas_plan.bddl.model import Scene
from aas_plan.bddl.nodes import PREDICATE_ARITY
from aas_plan.schema.catalog import Catalog, Threshold, load_catalog
from aas_plan.sim.assets import SimError, compile_model
from aas_plan.sim.frames import (
    IN_Z_SLACK,
    ON_XY_RADIUS,
    ON_Z_ABOVE,
    ON_Z_BELOW,
    UP_HEIGHT,
    Frames,
    contact_tables,
)
from aas_plan.sim.mj import (
    COLLIDING,
    ROBOT_PREFIXES,
    collision_geoms,
    geoms_of_bodies_named,
    joints_of,
    subtree,
)

if TYPE_CHECKING:
    from aas_plan.sim.demos import Demo

GroundAtom = tuple[str, ...]

#: Gripper geoms that make up each finger (robosuite's Panda gripper).
LEFT_FINGER = ("gripper0_finger1_collision", "gripper0_finger1_pad_collision")
RIGHT_FINGER = ("gripper0_finger2_collision", "gripper0_finger2_pad_collision")
#: The tests a replay evaluates, with their arity: LIBERO's predicates and the hand's two.
TESTS: Mapping[str, int] = {**PREDICATE_ARITY, "grasped": 1, "handempty": 0}


class _Kind(IntEnum):
    """How `atoms` evaluates a ground atom: one of the vectorised tables, or `holds` alone."""

    HANDEMPTY = 0
    GRASPED = 1
    UP = 2
    IN = 3
    ON_REGION = 4
    ON_ENTITY = 5
    SCALAR = 6


#: An atom list as `Replay._evaluate` reads it: kinds, first and second indices (`_plan`), the
#: joint tests and the atoms left to `holds` (`_joint_plan`).
_Layout = tuple[np.ndarray, np.ndarray, np.ndarray, "tuple[np.ndarray, ...] | None", np.ndarray]


@dataclass(frozen=True)
class _Entity:
    name: str
    body: int
    geoms: frozenset[int]
    joints: tuple[int, ...]
    thresholds: dict[str, Threshold]
    movable: bool


@dataclass(frozen=True)
class _Region:
    key: str
    site: int
    parent: int | None  # entity index; None for a workspace zone (LIBERO's TargetZone)
    joints: tuple[int, ...]
    thresholds: dict[str, Threshold]


@dataclass(frozen=True)
class TruthTable:
    """Truth values of ground atoms over frames: ``values[i, j]`` is atom j at ``frames[i]``."""

    atoms: tuple[GroundAtom, ...]
    frames: tuple[int, ...]
    values: np.ndarray

    def column(self, atom: Sequence[str]) -> np.ndarray:
        """One atom's values over the frames."""
        return self.values[:, self.atoms.index(tuple(atom))]

    def true_at(self, row: int) -> set[GroundAtom]:
        """The atoms true in row ``row``."""
        return {a for a, v in zip(self.atoms, self.values[row], strict=True) if v}

    def to_dict(self) -> dict[str, object]:
        """``{"frames": [...], "atoms": {"(in a b)": [true, …]}}``."""
        return {
            "frames": list(self.frames),
            "atoms": {f"({' '.join(a)})": self.values[:, j].tolist() for j, a in enumerate(self.atoms)},
        }


def hand_clear(data: mujoco.MjData, hand: np.ndarray) -> bool:
    """Nothing but the gripper itself touches the gripper (``hand``: `hand_geoms`; the contacts
    as last computed): an option that lets go has ended only so."""
    g1, g2 = data.contact.geom1[: data.ncon], data.contact.geom2[: data.ncon]
    return not bool(np.any(hand[g1] != hand[g2]))


class Replay:
    """A scene bound to a compiled model; set a flattened state, then ask about atoms."""

    def __init__(self, model: mujoco.MjModel, scene: Scene, catalog: Catalog | None = None) -> None:
        self.model = model
        self.data = mujoco.MjData(model)
        self.scene = scene
        self.demo: Demo | None = None
        catalog = catalog or load_catalog()
        self._entities: dict[str, int] = {}
        self._ents: list[_Entity] = []
        geom_owner = np.full(model.ngeom, -1, dtype=int)  # -1 until filled; then mapped to n below
        #: The table or floor (LIBERO does not instantiate it): whatever colliding geom belongs to
        #: no entity and not to the robot.
        self.workspaces = frozenset(n for n, c in scene.fixtures.items() if c in catalog.workspaces)
        for name, category in (*scene.objects.items(), *scene.fixtures.items()):
            if category in catalog.workspaces:
                continue  # LIBERO does not instantiate the table or floor
            body = self._id(mujoco.mjtObj.mjOBJ_BODY, f"{name}_main", "body")
            bodies = subtree(model, body)
            geoms = frozenset(int(g) for g in collision_geoms(model, bodies))
            joints = joints_of(model, bodies)
            cat = catalog.objects.get(category) or catalog.fixtures.get(category)
            index = len(self._ents)
            self._ents.append(
                _Entity(name, body, geoms, joints, dict(cat.thresholds) if cat else {}, name in scene.objects)
            )
            self._entities[name] = index
            geom_owner[list(geoms)] = index
        robot = geoms_of_bodies_named(model, ROBOT_PREFIXES)
        self._arena = (geom_owner < 0) & ~robot & (model.geom_group == COLLIDING)
        geom_owner[geom_owner < 0] = len(self._ents)  # the "not an entity" slot of the contact tables
        self._geom_owner = geom_owner
        self._finger = np.zeros(model.ngeom, dtype=np.int8)
        self._finger[[self._id(mujoco.mjtObj.mjOBJ_GEOM, g, "geom") for g in LEFT_FINGER]] = 1
        self._finger[[self._id(mujoco.mjtObj.mjOBJ_GEOM, g, "geom") for g in RIGHT_FINGER]] = 2
        self._regions: dict[str, _Region] = {}
        declared = set(scene.objects) | set(scene.fixtures)
        for key, region in scene.regions.items():
            if region.target not in declared:
                continue  # LIBERO drops a region whose target is not declared
            site = self._id(mujoco.mjtObj.mjOBJ_SITE, key, "site")
            parent = self._entities.get(region.target)
            joints = joints_of(model, {int(model.site_bodyid[site])})
            thresholds = self._ents[parent].thresholds if parent is not None else {}
            self._regions[key] = _Region(key, site, parent, joints, thresholds)
        self._contacts: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self._movable = np.array([e.movable for e in self._ents], dtype=bool)
        self._bodies = np.array([e.body for e in self._ents], dtype=int)
        self._sites = np.array([r.site for r in self._regions.values()], dtype=int)
        self._region_index = {k: i for i, k in enumerate(self._regions)}
        self._region_parent = np.array(
            [r.parent if r.parent is not None else -1 for r in self._regions.values()], dtype=int
        )

    # -- construction --------------------------------------------------------------------------

    @classmethod
    def from_xml(cls, xml: str, scene: Scene, assets_root: str | None = None) -> Replay:
        """Compile (or reuse) the model of a saved XML and bind the scene to it."""
        return cls(compile_model(xml, assets_root), scene)

    @classmethod
    def from_demo(cls, demo: Demo, scene: Scene, assets_root: str | None = None) -> Replay:
        """A replay of one demo: its own model, its states available to `atoms` by frame."""
        replay = cls.from_xml(demo.model_xml, scene, assets_root)
        replay.demo = demo
        return replay

    def _id(self, kind: mujoco.mjtObj, name: str, what: str) -> int:
        index = mujoco.mj_name2id(self.model, kind, name)
        if index < 0:
            count = {"body": self.model.nbody, "site": self.model.nsite, "geom": self.model.ngeom}[what]
            names = [mujoco.mj_id2name(self.model, kind, i) or "" for i in range(count)]
            close = difflib.get_close_matches(name, names, n=5, cutoff=0.5)
            raise SimError(f"the model has no {what} {name!r}; closest: {close or names[:10]}")
        return int(index)

    # -- state ---------------------------------------------------------------------------------

    def set_state(self, flat: Sequence[float] | np.ndarray) -> None:
        """Load LIBERO's flattened state ``[time, qpos, qvel]`` and compute poses and contacts."""
        state = np.asarray(flat, dtype=float)
        nq, nv = self.model.nq, self.model.nv
        if state.shape != (1 + nq + nv,):
            raise SimError(
                f"a state of this model has {1 + nq + nv} values (1 + nq {nq} + nv {nv}), got {state.shape}"
            )
        self.data.time = state[0]
        self.data.qpos[:] = state[1 : 1 + nq]
        self.data.qvel[:] = state[1 + nq :]
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_collision(self.model, self.data)
        self._contacts = None  # read from data.contact when first asked

    def on_workspace(self, name: str) -> bool:
        """Whether object ``name`` touches the table or floor (the arena's own colliding geoms)."""
        x = self._entity(name)
        ncon = self.data.ncon
        g1, g2 = self.data.contact.geom1[:ncon], self.data.contact.geom2[:ncon]
        owner = self._geom_owner
        return bool(np.any(((owner[g1] == x) & self._arena[g2]) | ((owner[g2] == x) & self._arena[g1])))

    def _contact_tables(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Entity×entity contact matrix and which entities touch the left and right finger."""
        if self._contacts is None:
            geoms = self.data.contact.geom[: self.data.ncon]
            pairs, left, right = contact_tables(self, geoms, np.zeros(len(geoms), dtype=int), 1)
            self._contacts = (pairs[0], left[0], right[0])
        return self._contacts

    # -- predicates ----------------------------------------------------------------------------

    def _contact(self, a: int, b: int) -> bool:
        return bool(self._contact_tables()[0][a, b])

    def _pos(self, entity: int) -> np.ndarray:
        position: np.ndarray = self.data.xpos[self._ents[entity].body]
        return position

    def knows(self, name: str) -> bool:
        """Whether ``name`` is an entity, a region or the workspace this replay can evaluate."""
        return name in self._entities or name in self._regions or name in self.workspaces

    def _entity(self, name: str) -> int:
        if name not in self._entities:
            raise SimError(
                f"{name!r} is not an object or fixture of this scene; it has {sorted(self._entities)}"
            )
        return self._entities[name]

    def _in_margin(self, x: int, region: _Region) -> float:
        """How far x's origin lies inside In's box (LIBERO §2.3); In holds iff it is > 0."""
        p = self._pos(x)
        c = self.data.site_xpos[region.site]
        rot = self.data.site_xmat[region.site].reshape(3, 3)
        extent = np.abs(rot @ self.model.site_size[region.site])
        low, high = c - extent, c + extent
        low[2] -= IN_Z_SLACK
        return float(np.min(np.minimum(p - low, high - p)))

    def _on_margin(self, x: int, region: _Region, xy_slack: float = 0.0) -> float:
        """How far x's origin lies inside On's window above a region (LIBERO §2.4), > 0 inside;
        ``xy_slack`` grows the window's x and y half-extents and lowers its bottom as much (an
        object whose origin sits low in it, a butter pack on the floor, rests below the window)."""
        p = self._pos(x)
        c = self.data.site_xpos[region.site]
        rot = self.data.site_xmat[region.site].reshape(3, 3)
        s = self.model.site_size[region.site]
        d = rot @ (p - c)  # LIBERO multiplies by site_xmat itself (not its transpose)
        return float(
            min(
                s[0] + xy_slack - abs(d[0]),
                s[1] + xy_slack - abs(d[1]),
                d[2] - (s[2] - ON_Z_BELOW - xy_slack),
                s[2] + ON_Z_ABOVE - d[2],
            )
        )

    def _in(self, x: int, region: _Region) -> bool:
        return self._in_margin(x, region) > 0

    def _on_region(self, x: int, region: _Region) -> bool:
        touching = region.parent is None or self._contact(region.parent, x)
        return self._on_margin(x, region) > 0 and touching

    def _on_entity(self, x: int, y: int) -> bool:
        px, py = self._pos(x), self._pos(y)
        return bool(py[2] <= px[2] and self._contact(y, x) and np.linalg.norm(px[:2] - py[:2]) < ON_XY_RADIUS)

    def _joint_test(
        self, joints: Iterable[int], thresholds: dict[str, Threshold], test: str, every: bool
    ) -> bool:
        threshold = thresholds.get(test)
        if threshold is None:
            raise SimError(f"LIBERO defines no {test!r} test here")
        values = [threshold.test(float(self.data.qpos[self.model.jnt_qposadr[j]])) for j in joints]
        return all(values) if every else any(values)

    def _unit(self, name: str) -> tuple[tuple[int, ...], dict[str, Threshold]]:
        if name in self._regions:
            region = self._regions[name]
            return region.joints, region.thresholds
        entity = self._ents[self._entity(name)]
        if entity.movable:
            raise SimError(f"{name!r} is a movable object: LIBERO's open/close/turnon/turnoff do not apply")
        return entity.joints, entity.thresholds

    def joints(self, name: str) -> tuple[int, ...]:
        """The articulation joints LIBERO's Open/Close/TurnOn/TurnOff read for a unit (a region
        site or a fixture), in document order."""
        return self._unit(name)[0]

    def thresholds(self, name: str) -> dict[str, Threshold]:
        """LIBERO's joint tests for a unit by predicate (``open``, ``close``, ``turnon``, ``turnoff``)."""
        return dict(self._unit(name)[1])

    def holds(self, predicate: str, *args: str) -> bool:
        """Whether an atom holds in the current state, e.g. ``holds("in", "bowl_1", "drawer")``."""
        pred = predicate.lower()
        if pred not in TESTS:
            raise SimError(f"unknown predicate {predicate!r}; known: {', '.join(TESTS)}")
        arity = TESTS[pred]
        if len(args) != arity:
            raise SimError(f"{pred} takes {arity} argument(s), got {len(args)}")
        if pred == "handempty":
            _, left, right = self._contact_tables()
            return not bool(np.any(left & right & self._movable))
        if pred in ("in", "on"):
            x = self._entity(args[0])
            target = args[1]
            if target in self._regions:
                region = self._regions[target]
                return self._in(x, region) if pred == "in" else self._on_region(x, region)
            if pred == "in":
                raise SimError(f"In needs a region as its second argument, got {target!r}")
            return self._on_entity(x, self._entity(target))
        if pred == "up":
            return bool(self._pos(self._entity(args[0]))[2] >= UP_HEIGHT)
        if pred == "grasped":
            x = self._entity(args[0])
            _, left, right = self._contact_tables()
            return bool(left[x] and right[x])
        joints, thresholds = self._unit(args[0])
        every = pred in ("close", "turnoff")
        if not joints:  # LIBERO's vacuous cases: Open/TurnOn false, Close/TurnOff true
            return every
        return self._joint_test(joints, thresholds, pred, every)

    def margin(self, predicate: str, *args: str) -> float | None:
        """For In and On over a region: how far (m) the body origin is inside the test's box
        (negative: outside). None for atoms decided by contacts or joints."""
        pred = predicate.lower()
        if pred not in ("in", "on") or len(args) != 2 or args[1] not in self._regions:
            return None
        x, region = self._entity(args[0]), self._regions[args[1]]
        return self._in_margin(x, region) if pred == "in" else self._on_margin(x, region)

    def rests_on(self, name: str, support: str) -> bool | None:
        """Whether object ``name`` touches entity ``support`` from above (its origin no lower):
        LIBERO's On on an entity without its 3 cm centring. None when ``support`` is a region."""
        if support not in self._entities:
            return None
        x, y = self._entity(name), self._entities[support]
        return bool(self._pos(y)[2] <= self._pos(x)[2] and self._contact(y, x))

    def rests_in_zone(self, name: str, zone: str, xy_slack: float) -> bool | None:
        """For a workspace zone (a table area, LIBERO's TargetZone): On with the zone's x/y
        half-extents grown by ``xy_slack`` and its window's bottom lowered as much. None when
        ``zone`` is a fixture's region."""
        region = self._regions.get(zone)
        if region is None or region.parent is not None:
            return None
        return self._on_margin(self._entity(name), region, xy_slack) > 0

    # -- tables --------------------------------------------------------------------------------

    def ground_atoms(self) -> list[GroundAtom]:
        """Every atom of the scene that LIBERO (or the schema) can evaluate."""
        names = [e.name for e in self._ents]
        movable = [e.name for e in self._ents if e.movable]
        atoms: list[GroundAtom] = [("handempty",)]
        atoms += [("grasped", m) for m in movable] + [("up", m) for m in movable]
        for x in names:
            atoms += [("in", x, r) for r in self._regions]
            atoms += [("on", x, r) for r in self._regions if self._regions[r].parent != self._entities[x]]
            atoms += [("on", x, y) for y in names if y != x]
        units = [(r.key, r.thresholds, r.joints) for r in self._regions.values()]
        units += [(e.name, e.thresholds, e.joints) for e in self._ents if not e.movable]
        for name, thresholds, joints in units:
            if joints:
                atoms += [(p, name) for p in ("open", "close", "turnon", "turnoff") if p in thresholds]
        return atoms

    def _plan(self, atoms: Sequence[GroundAtom]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Each atom as (kind, i, j) for the vectorised evaluation (`_Kind`; SCALAR: `holds`)."""
        kinds, first, second = [], [], []
        for atom in atoms:
            pred, args = atom[0].lower(), atom[1:]
            kind, i, j = _Kind.SCALAR, 0, 0
            if pred == "handempty":
                kind = _Kind.HANDEMPTY
            elif pred in ("grasped", "up") and args[0] in self._entities:
                kind, i = (_Kind.GRASPED if pred == "grasped" else _Kind.UP), self._entities[args[0]]
            elif pred in ("in", "on") and len(args) == 2 and args[0] in self._entities:
                i = self._entities[args[0]]
                if args[1] in self._regions:
                    kind, j = (_Kind.IN if pred == "in" else _Kind.ON_REGION), self._region_index[args[1]]
                elif pred == "on" and args[1] in self._entities:
                    kind, j = _Kind.ON_ENTITY, self._entities[args[1]]
            kinds.append(kind)
            first.append(i)
            second.append(j)
        return np.array(kinds, dtype=int), np.array(first, dtype=int), np.array(second, dtype=int)

    def _joint_plan(
        self, atoms: Sequence[GroundAtom], candidates: np.ndarray
    ) -> tuple[tuple[np.ndarray, ...] | None, np.ndarray]:
        """Open/Close/TurnOn/TurnOff atoms as flat joint tests (qpos address, comparison, limit),
        one run of joints per atom; the rest stay for `holds`."""
        codes = {"<": 0, "<=": 1, ">": 2, ">=": 3}
        index: list[int] = []
        adrs: list[int] = []
        ops: list[int] = []
        limits: list[float] = []
        starts: list[int] = []
        every: list[bool] = []
        rest: list[int] = []
        for j in candidates:
            pred, args = atoms[j][0].lower(), atoms[j][1:]
            unit = None
            if pred in ("open", "close", "turnon", "turnoff") and len(args) == 1:
                name = args[0]
                if name in self._regions or (
                    name in self._entities and not self._ents[self._entities[name]].movable
                ):
                    unit = self._unit(name)
            if unit is None or not unit[0] or pred not in unit[1]:
                rest.append(j)
                continue
            joints, thresholds = unit
            threshold = thresholds[pred]
            index.append(j)
            starts.append(len(adrs))
            every.append(pred in ("close", "turnoff"))
            for joint in joints:
                adrs.append(self.model.jnt_qposadr[joint])
                ops.append(codes[threshold.op])
                limits.append(threshold.value)
        if not index:
            return None, np.asarray(candidates, dtype=int)
        plan = (
            np.asarray(index),
            np.asarray(adrs),
            np.asarray(ops),
            np.asarray(limits, dtype=float),
            np.asarray(starts),
            np.asarray(every),
        )
        return plan, np.asarray(rest, dtype=int)

    def _layout(self, atoms: Sequence[GroundAtom]) -> _Layout:
        """How `_evaluate` reads each atom (`_plan`), the joint tests, and what `holds` alone decides."""
        kinds, first, second = self._plan(atoms)
        joint_atoms, fallback = self._joint_plan(atoms, np.flatnonzero(kinds == _Kind.SCALAR))
        return kinds, first, second, joint_atoms, fallback

    def _needs(self, layout: _Layout) -> tuple[bool, bool]:
        """Whether these atoms read poses, and whether they read contacts too."""
        kinds, _, second, _, fallback = layout
        contacts = bool(len(fallback)) or bool(
            np.any(np.isin(kinds, (_Kind.HANDEMPTY, _Kind.GRASPED, _Kind.ON_ENTITY)))
        )
        contacts = contacts or bool(np.any(self._region_parent[second[kinds == _Kind.ON_REGION]] >= 0))
        poses = contacts or bool(np.any(np.isin(kinds, (_Kind.UP, _Kind.IN, _Kind.ON_REGION))))
        return poses, contacts

    def _evaluate(
        self, frames: Frames, atoms: Sequence[GroundAtom], layout: _Layout | None = None
    ) -> np.ndarray:
        """(S, len(atoms)) the atoms' values on the states ``frames`` recorded: joint tests
        from the states' qpos, each other kind one array expression over all states."""
        kinds, first, second, joint_atoms, fallback = layout or self._layout(atoms)
        rows = frames.states
        values = np.zeros((len(rows), len(atoms)), dtype=bool)
        if joint_atoms is not None:
            index, adrs, ops, limits, starts, every = joint_atoms
            q = rows[:, 1 + adrs]
            passed = np.choose(ops, [q < limits, q <= limits, q > limits, q >= limits])
            values[:, index] = np.where(
                every,
                np.logical_and.reduceat(passed, starts, axis=1),
                np.logical_or.reduceat(passed, starts, axis=1),
            )
        for kind in {_Kind(k) for k in kinds.tolist()} - {_Kind.SCALAR}:
            mask = kinds == kind
            x, y = first[mask], second[mask]
            if kind == _Kind.HANDEMPTY:
                values[:, mask] = ~np.any(frames.left & frames.right & self._movable, axis=1)[:, None]
            elif kind == _Kind.GRASPED:
                values[:, mask] = frames.left[:, x] & frames.right[:, x]
            elif kind == _Kind.UP:
                values[:, mask] = frames.xpos[:, self._bodies[x], 2] >= UP_HEIGHT
            elif kind == _Kind.IN:
                values[:, mask] = frames.in_region(x, y)
            elif kind == _Kind.ON_REGION:
                values[:, mask] = frames.on_region(x, y)
            else:
                values[:, mask] = frames.on_entity(x, y)
        if len(fallback):  # atoms only `holds` decides (it raises on a bad one): state by state
            for row, state in enumerate(rows):
                self.set_state(state)
                for j in fallback:
                    values[row, j] = self.holds(*atoms[j])
        return values

    def atoms(
        self,
        frames: Sequence[int] | None = None,
        *,
        states: np.ndarray | None = None,
        atoms: Sequence[GroundAtom] | None = None,
    ) -> TruthTable:
        """The truth table of ``atoms`` (default: every ground atom) over the demo's ``frames``,
        or over explicit ``states`` (rows of flattened states).

        Only what the atoms read is computed (`Frames`): joint tests straight from the states'
        qpos, poses by one ``mj_kinematics`` a state, contacts by ``mj_collision`` only where
        an atom needs them; each kind of atom is then one array expression over all states (the
        formulas of `_in_margin`, `_on_margin` and `_on_entity`; the agreement test checks both
        paths give the same value on every state). The replay is left in the last state."""
        if states is None:
            if self.demo is None or frames is None:
                raise SimError("give frames of the demo this replay came from, or explicit states")
            states = self.demo.states_at(frames)
        rows = np.atleast_2d(np.asarray(states, dtype=float))
        nq, nv = self.model.nq, self.model.nv
        if rows.shape[1:] != (1 + nq + nv,):
            size = f"{1 + nq + nv} values (1 + nq {nq} + nv {nv})"
            raise SimError(f"a state of this model has {size}, got {rows.shape[1:]}")
        chosen = tuple(tuple(a) for a in (atoms if atoms is not None else self.ground_atoms()))
        layout = self._layout(chosen)
        poses, contacts = self._needs(layout)
        values = self._evaluate(Frames(self, rows, poses=poses, contacts=contacts), chosen, layout)
        return TruthTable(chosen, tuple(frames) if frames is not None else tuple(range(len(rows))), values)
