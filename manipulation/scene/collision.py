"""Collision queries on the composite scene, naming the bodies that touch."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from manipulation.scene.builder import Scene


@dataclass(frozen=True)
class Contact:
    """Two geometries in collision, with the bodies (robot, object, environment) they belong to."""

    geometry_a: str
    geometry_b: str
    owner_a: str
    owner_b: str

    def __str__(self) -> str:
        return f"{self.geometry_a} <-> {self.geometry_b}"


class CollisionChecker:
    """Owns its pinocchio/coal data; pairs can be switched off (e.g. a held object and its
    gripper's fingers) without rebuilding the model.

    :meth:`is_collision_free` runs coal's broad phase first (a sweep-and-prune over the
    geometries' world AABBs, pinocchio's ``BroadPhaseManager``): only the active pairs whose
    boxes overlap reach the narrow phase, the same answer for a fraction of the pairs (a
    humanoid's 427 pairs, most of them far apart at any configuration). The manager grows
    each box by half of the largest security margin of its geometry's active pairs, at every
    update, so margins and pairs switched off after it is built are honoured."""

    def __init__(self, scene: Scene) -> None:
        self.scene = scene
        self.model = scene.model
        self.geom = scene.geom
        self.data = scene.model.createData()
        self.gdata = pin.GeometryData(scene.geom)
        self._active = np.ones(len(scene.geom.collisionPairs), dtype=bool)
        self._broad = _broad_phase(scene.model, scene.geom, self.gdata)

    def set_active_pairs(self, active: np.ndarray) -> None:
        self._active = np.asarray(active, dtype=bool)
        for k, on in enumerate(self._active):
            self.gdata.activateCollisionPair(k) if on else self.gdata.deactivateCollisionPair(k)

    def pair_indices_between(self, owner_a: str, owner_b: str) -> list[int]:
        owners = self.scene.geometry_owner
        out = []
        for k, p in enumerate(self.geom.collisionPairs):
            pair = {owners[p.first], owners[p.second]}
            if pair == {owner_a, owner_b}:
                out.append(k)
        return out

    def is_collision_free(self, q: np.ndarray) -> bool:
        if self._broad is None:
            return not pin.computeCollisions(self.model, self.data, self.geom, self.gdata, q, True)
        return not pin.computeCollisions(self.model, self.data, self._broad, q, True)

    def contacts(self, q: np.ndarray) -> list[Contact]:
        """Every colliding pair at ``q``."""
        # a fresh GJK guess per query: a guess cached by an earlier query can miss deep,
        # symmetric overlaps (coal 3 warm start)
        for req in self.gdata.collisionRequests:
            req.cached_gjk_guess = np.array([1.0, 0.0, 0.0])
        pin.computeCollisions(self.model, self.data, self.geom, self.gdata, q, False)
        out = []
        owners = self.scene.geometry_owner
        for k, res in enumerate(self.gdata.collisionResults):
            if self._active[k] and res.isCollision():
                p = self.geom.collisionPairs[k]
                ga, gb = self.geom.geometryObjects[p.first], self.geom.geometryObjects[p.second]
                out.append(Contact(ga.name, gb.name, owners[p.first], owners[p.second]))
        return out


def _broad_phase(model: pin.Model, geom: pin.GeometryModel, gdata: pin.GeometryData):
    """The broad phase over ``gdata`` (the class docstring), or ``None`` where a geometry's
    local box has no volume or no finite one (a flat or unbounded shape): pinocchio's
    manager leaves a degenerate box out of every pair, which would miss its collisions,
    and the pairwise loop answers instead."""
    for go in geom.geometryObjects:
        go.geometry.computeLocalAABB()
        volume = go.geometry.aabb_local.volume()
        if not (0.0 < volume < np.inf):
            return None
    return pin.BroadPhaseManager_SSaPCollisionManager(model, geom, gdata)
