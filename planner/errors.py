"""The planner's error hierarchy; each error has a stable machine-readable ``code``."""

from __future__ import annotations


class PlannerError(Exception):
    """Base of every error the planner raises on purpose.

    ``code`` is stable and machine-readable; the message names the joint, obstacle or value at
    fault.
    """

    code = "planner_error"

    def __init__(self, message: str, *, field: str | None = None):
        super().__init__(message)
        self.message = message
        self.field = field


class InvalidInput(PlannerError):
    """A number is out of its physical range (negative radius, NaN, ...)."""

    code = "invalid_input"


class InvalidRobot(PlannerError):
    """A custom robot's URDF or description cannot be used (the message names the element)."""

    code = "invalid_robot"


class UnreachablePose(PlannerError):
    """No joint configuration within the limits reaches the requested container pose."""

    code = "unreachable_pose"


class UnreachableStart(UnreachablePose):
    code = "unreachable_start"


class UnreachableGoal(UnreachablePose):
    code = "unreachable_goal"


class InCollision(PlannerError):
    """The start or the goal configuration touches an obstacle."""

    code = "in_collision"


class StartInCollision(InCollision):
    code = "start_in_collision"


class GoalInCollision(InCollision):
    code = "goal_in_collision"


class Infeasible(PlannerError):
    """The problem has no solution (contradictory limits, blocked path, ...)."""

    code = "infeasible"


class PathBlocked(Infeasible):
    """The path search (planner.search) tried every pose of its lattice reachable from the
    start, then from the goal, and never joined them: no collision-free path exists at the
    lattice's resolution. The message gives the lattice and what stopped most of its poses."""

    code = "path_blocked"


class SolverFailed(PlannerError):
    """IPOPT did not converge to a point that passes verification."""

    code = "solver_failed"


class VerificationFailed(PlannerError):
    """A finished trajectory failed an independent check; it is never returned."""

    code = "verification_failed"


class WouldSpill(PlannerError):
    """No verified motion keeps the wave at the wall below the rim less the spill margin."""

    code = "would_spill"


class DeadlineExceeded(PlannerError):
    code = "deadline_exceeded"
