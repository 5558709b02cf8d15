"""The package's structure: no import cycle inside ``search/`` or ``jgt/`` (an import inside a
function counts: the modules still depend on each other), the layers point one way (``search``
<- ``jgt`` <- ``experiments``, ``benchmarks``), and no module takes anything but ``main`` from a
command's module (what several commands share lives in library modules)."""

import ast
import os

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PACKAGES = ("search", "jgt", "experiments", "benchmarks")


def _modules() -> dict[str, str]:
    out = {}
    for pkg in PACKAGES:
        for dirpath, _, files in os.walk(os.path.join(ROOT, pkg)):
            for f in files:
                if f.endswith(".py"):
                    path = os.path.join(dirpath, f)
                    rel = os.path.relpath(path, ROOT)[:-3].replace(os.sep, ".")
                    out[rel.removesuffix(".__init__")] = path
    return out


MODULES = _modules()


def _imports(path: str) -> list[tuple[str, tuple[str, ...]]]:
    """(module imported, names taken from it) for every import in the file, at any depth."""
    tree = ast.parse(open(path).read())
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(a.name, ()) for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = tuple(a.name for a in node.names)
            # ``from pkg import mod`` imports the module pkg.mod
            subs = [f"{node.module}.{n}" for n in names if f"{node.module}.{n}" in MODULES]
            out += [(s, ()) for s in subs] or [(node.module, names)]
    return out


def _graph(packages: tuple[str, ...]) -> dict[str, set[str]]:
    g: dict[str, set[str]] = {}
    for mod, path in MODULES.items():
        if mod.split(".")[0] not in packages:
            continue
        deps = set()
        for target, _ in _imports(path):
            # importing a.b.c loads a and a.b too, but a package's __init__ re-exporting its
            # modules is not a dependency of those modules on each other: count the target only
            if target in MODULES and target != mod and target.split(".")[0] in packages:
                deps.add(target)
        g[mod] = deps
    return g


def find_cycle(g: dict[str, set[str]]) -> list[str] | None:
    """One cycle of ``g`` (its modules in order), or None."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(n):
        state[n] = 1
        stack.append(n)
        for m in sorted(g.get(n, ())):
            if state.get(m) == 1:
                return stack[stack.index(m) :] + [m]
            if m not in state and (c := visit(m)):
                return c
        stack.pop()
        state[n] = 2
        return None

    for n in sorted(g):
        if n not in state and (c := visit(n)):
            return c
    return None


def test_cycle_finder_finds_a_cycle_and_only_a_cycle():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b", "c"}, "b": {"c"}, "c": set()}) is None


@pytest.mark.parametrize("package", ["search", "jgt"])
def test_no_import_cycle(package):
    g = _graph((package,))
    # the package's own __init__ re-exports its modules: leave it out of the cycle check
    g.pop(package, None)
    g = {k: {d for d in v if d != package} for k, v in g.items()}
    assert len(g) > 5
    assert find_cycle(g) is None, find_cycle(g)


def test_layers_point_one_way():
    below = {"search": (), "jgt": ("search",), "experiments": ("search", "jgt"), "benchmarks": PACKAGES}
    for mod, path in MODULES.items():
        layer = mod.split(".")[0]
        for target, _ in _imports(path):
            top = target.split(".")[0]
            if top in PACKAGES and top != layer:
                assert top in below[layer], f"{mod} imports {target}"


def _is_command(mod: str) -> bool:
    src = open(MODULES[mod]).read()
    return "def main(" in src and 'if __name__ == "__main__"' in src


def test_no_module_takes_more_than_main_from_a_command():
    for mod, path in MODULES.items():
        for target, names in _imports(path):
            if target in MODULES and target != mod and _is_command(target):
                assert set(names) <= {"main"}, f"{mod} takes {names} from the command {target}"
