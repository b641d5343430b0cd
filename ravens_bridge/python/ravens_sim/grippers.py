"""End effectors: suction (nine tasks) and spatula (sweeping-piles), docs/benchmark.md section 5.

Both are separate bodies held to the arm's tool0 link by fixed constraints.
The suction reproduces the original's attach/release semantics (5.1, 17.4):
attachment to the *last* tip contact if it is a rigid task object, "active"
whenever the tip touched anything, and a grasp check that tests whether an
attachment constraint exists.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pybullet as p

from . import assets
from .constants import TOOL0_LINK
from .geometry import compose, invert

if TYPE_CHECKING:
    from .env import Environment

#: Spawn poses at home: position and rpy (π, 0, 0) = quaternion (1, 0, 0, 0).
_FLIPPED = (1.0, 0.0, 0.0, 0.0)
_BASE_SPAWN = ((0.487, 0.109, 0.438), _FLIPPED)
_HEAD_SPAWN = ((0.487, 0.109, 0.347), _FLIPPED)


class Suction:
    """Suction gripper (docs/benchmark.md §5.1).

    Args:
        env: the environment (its robot must be loaded).
    """

    def __init__(self, env: Environment):
        self.env = env
        cid = env.client
        self.base = env.load_body(assets.suction_base(), _BASE_SPAWN)
        p.createConstraint(env.robot, TOOL0_LINK, self.base, -1, p.JOINT_FIXED, (0, 0, 0),
                           (0, 0, 0), (0, 0, 0.01), physicsClientId=cid)
        self.body = env.load_body(assets.suction_head(), _HEAD_SPAWN)
        mount = p.createConstraint(env.robot, TOOL0_LINK, self.body, -1, p.JOINT_FIXED, (0, 0, 0),
                                   (0, 0, 0), (0, 0, -0.08), physicsClientId=cid)
        p.changeConstraint(mount, maxForce=50, physicsClientId=cid)
        self.activated = False
        self.attachment: int | None = None
        self.held: int | None = None

    def activate(self) -> None:
        """Attach the last-contacted rigid object, if any (docs/benchmark.md §5.1 "Activate")."""
        if self.activated:
            return
        cid = self.env.client
        points = p.getContactPoints(bodyA=self.body, linkIndexA=0, physicsClientId=cid)
        if not points:
            return
        obj, link = points[-1][2], points[-1][4]
        if obj in self.env.objects["rigid"]:
            tip = p.getLinkState(self.body, 0, physicsClientId=cid)
            obj_pose = p.getBasePositionAndOrientation(obj, physicsClientId=cid)
            offset = compose(invert((np.array(tip[0]), np.array(tip[1]))),
                             (np.array(obj_pose[0]), np.array(obj_pose[1])))
            self.attachment = p.createConstraint(
                self.body, 0, obj, link, p.JOINT_FIXED, (0, 0, 0), tuple(offset[0]),
                (0, 0, 0), tuple(offset[1]), (0, 0, 0, 1), physicsClientId=cid)
            self.held = obj
        self.activated = True

    def release(self) -> None:
        """Deactivate and drop the attachment, if there is one."""
        if not self.activated:
            return
        self.activated = False
        if self.attachment is not None:
            p.removeConstraint(self.attachment, physicsClientId=self.env.client)
            self.attachment = None
            self.held = None

    def detect_contact(self) -> bool:
        """Tip contact when empty; held-object contact with anything but the head otherwise.

        Returns:
            Whether the contact test fires.
        """
        cid = self.env.client
        if self.held is None:
            return len(p.getContactPoints(bodyA=self.body, linkIndexA=0, physicsClientId=cid)) > 0
        points = p.getContactPoints(bodyA=self.held, physicsClientId=cid)
        return any(pt[2] != self.body for pt in points)

    def check_grasp(self) -> bool:
        """Whether an object is attached.

        Returns:
            True iff an attachment constraint exists.
        """
        return self.attachment is not None


class Spatula:
    """Spatula for pushing (docs/benchmark.md §5.2); activation, release and contact are no-ops.

    Args:
        env: the environment (its robot must be loaded).
    """

    def __init__(self, env: Environment):
        self.env = env
        self.body = env.load_body(assets.spatula(), _BASE_SPAWN)
        p.createConstraint(env.robot, TOOL0_LINK, self.body, -1, p.JOINT_FIXED, (0, 0, 0),
                           (0, 0, 0), (0, 0, 0.01), physicsClientId=env.client)
        self.activated = False

    def activate(self) -> None:
        """No-op."""

    def release(self) -> None:
        """No-op."""

    def detect_contact(self) -> bool:
        """Always False.

        Returns:
            False.
        """
        return False

    def check_grasp(self) -> bool:
        """Always False.

        Returns:
            False.
        """
        return False


END_EFFECTORS = {"suction": Suction, "spatula": Spatula}
