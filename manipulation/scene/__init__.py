"""The composite scene: pinocchio model of every robot and object, coal collision model, named frames."""

from manipulation.scene.builder import Scene, build_scene
from manipulation.scene.collision import CollisionChecker

__all__ = ["CollisionChecker", "Scene", "build_scene"]
