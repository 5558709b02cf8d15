"""Multi-agent path finding on roadmaps: workspaces, roadmaps, instances, conflicts, validation.

No neural-network code lives here; ``jgt`` plugs into the planners through their heuristic
interface.
"""

from search.cbs import ConflictBasedSearch
from search.conflicts import Conflict, ConflictDetector, ConflictTable
from search.environments import Environment, make_box, make_environment, make_maze
from search.errors import InputError
from search.heuristics import Candidate, FocalHeuristic, make_heuristic
from search.instance import Instance, load_instance, random_agents, random_instance
from search.options import PRESETS, CBSOptions
from search.planners import PLANNERS, plan
from search.result import PlanResult, Stats
from search.roadmap import Roadmap, build_roadmap
from search.validate import validate
from search.workspace import Obstacle, Workspace

__all__ = [
    "PLANNERS",
    "PRESETS",
    "CBSOptions",
    "Candidate",
    "Conflict",
    "ConflictBasedSearch",
    "ConflictDetector",
    "ConflictTable",
    "Environment",
    "FocalHeuristic",
    "InputError",
    "Instance",
    "Obstacle",
    "PlanResult",
    "Roadmap",
    "Stats",
    "Workspace",
    "build_roadmap",
    "load_instance",
    "make_box",
    "make_environment",
    "make_heuristic",
    "make_maze",
    "plan",
    "random_agents",
    "random_instance",
    "validate",
]
