"""Multi-agent path finding on roadmaps: workspaces, roadmaps, instances, conflicts, validation.

No neural-network code lives here; ``jgt`` plugs into the planners through their heuristic
interface.
"""

from search.conflicts import Conflict, ConflictDetector, ConflictTable
from search.environments import Environment, make_box, make_environment, make_maze
from search.errors import InputError
from search.instance import Instance, load_instance, random_agents, random_instance
from search.roadmap import Roadmap, build_roadmap
from search.validate import validate
from search.workspace import Obstacle, Workspace

__all__ = [
    "Conflict", "ConflictDetector", "ConflictTable", "Environment", "InputError", "Instance", "Obstacle",
    "Roadmap", "Workspace", "build_roadmap", "load_instance", "make_box", "make_environment", "make_maze",
    "random_agents", "random_instance", "validate",
]
