"""The layering of the packages, read from the source with ``ast`` (no ROS, nothing imported).

(a) Flight software (detumble_ctrl, nmpc_guidance, gnc_mission when it exists) imports nothing of
    the plant packages (orbit_plant, attitude_plant): on a spacecraft the plant is the world, not
    a library.
(b) gnc_core is the functional core: it imports no rclpy, rosidl, gnc_msgs or gnc_sim.
(c) The module import graph inside gnc_core is acyclic.

Every ``import`` and ``from ... import`` counts, at module level and inside functions (a
function-level import is still a dependency, only a later one).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parent.parent / 'ros2_ws' / 'src'
FLIGHT_PACKAGES = ('detumble_ctrl', 'nmpc_guidance', 'gnc_mission')
PLANT_PACKAGES = ('orbit_plant', 'attitude_plant')
CORE_FORBIDDEN = ('rclpy', 'rosidl', 'gnc_msgs', 'gnc_sim')


def package_modules(package: str) -> dict[str, Path]:
    """{dotted module name: source file} of a workspace package ({} if it does not exist)."""
    root = SRC / package / package
    if not root.is_dir():
        return {}
    modules = {}
    for path in sorted(root.rglob('*.py')):
        parts = list(path.relative_to(root.parent).with_suffix('').parts)
        if parts[-1] == '__init__':
            parts.pop()
        modules['.'.join(parts)] = path
    return modules


def imported_names(module: str, path: Path) -> set[str]:
    """Absolute dotted names ``module`` imports (``from a.b import c`` gives a.b and a.b.c;
    relative imports resolved against the module's package)."""
    is_package = path.name == '__init__.py'
    package = module if is_package else module.rpartition('.')[0]
    names = set()
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ''
            if node.level:
                anchor = package.split('.')[:len(package.split('.')) - (node.level - 1)]
                base = '.'.join(anchor + ([base] if base else []))
            names.add(base)
            names.update(f'{base}.{alias.name}' for alias in node.names if alias.name != '*')
    return names


def top_level(name: str) -> str:
    return name.split('.')[0]


def test_the_parser_sees_function_level_and_relative_imports(tmp_path):
    """The checks below are only as good as this reader: it must see an import in a function and
    resolve a relative one."""
    pkg = tmp_path / 'pkg'
    pkg.mkdir()
    (pkg / '__init__.py').write_text('')
    source = pkg / 'mod.py'
    source.write_text('from . import sibling\nfrom ..other import thing\n'
                      'def f():\n    import attitude_plant.params\n    from rclpy.node import Node\n')
    names = imported_names('top.pkg.mod', source)
    assert {'top.pkg.sibling', 'top.other.thing', 'attitude_plant.params', 'rclpy.node'} <= names


@pytest.mark.parametrize('package', FLIGHT_PACKAGES)
def test_flight_software_imports_no_plant_package(package):
    modules = package_modules(package)
    if package != 'gnc_mission':          # gnc_mission is checked once it exists
        assert modules, f'no sources found for {package} under {SRC}'
    offending = sorted(f'{module} imports {name}'
                       for module, path in modules.items()
                       for name in imported_names(module, path)
                       if top_level(name) in PLANT_PACKAGES)
    assert not offending, '\n'.join(offending)


def test_flight_packages_do_not_declare_a_plant_dependency():
    """package.xml says the same as the imports: no flight package depends on a plant package."""
    for package in FLIGHT_PACKAGES:
        manifest = SRC / package / 'package.xml'
        if not manifest.exists():
            continue
        text = manifest.read_text()
        for plant in PLANT_PACKAGES:
            assert f'>{plant}<' not in text, f'{package}/package.xml depends on {plant}'


def forbidden_in_core(name: str) -> bool:
    """rclpy, gnc_msgs, gnc_sim and any rosidl_* distribution (rosidl_runtime_py, ...)."""
    top = top_level(name)
    return top in CORE_FORBIDDEN or top.startswith('rosidl')


def test_gnc_core_imports_no_ros_and_no_sim():
    modules = package_modules('gnc_core')
    assert modules
    offending = sorted(f'{module} imports {name}'
                       for module, path in modules.items()
                       for name in imported_names(module, path)
                       if forbidden_in_core(name))
    assert not offending, '\n'.join(offending)


def module_graph(package: str) -> dict[str, set[str]]:
    """{module: the package's modules it imports} (``from a import b`` counts a.b if it is a
    module, else a; importing a submodule also runs its packages' __init__, which is not counted:
    the __init__ files of gnc_core import nothing)."""
    modules = package_modules(package)
    graph = {}
    for module, path in modules.items():
        targets = set()
        for name in imported_names(module, path):
            if name in modules:
                targets.add(name)
            elif name.rpartition('.')[0] in modules:
                targets.add(name.rpartition('.')[0])    # from module import function
        targets.discard(module)
        graph[module] = targets
    return graph


def cycles(graph: dict[str, set[str]]) -> list[tuple[str, ...]]:
    """The strongly connected components with more than one module (Tarjan), each sorted."""
    index, low, stack, on_stack, found = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(tuple(sorted(component)))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_the_cycle_finder_finds_a_cycle_through_three_modules():
    graph = {'a': {'b'}, 'b': {'c'}, 'c': {'a'}, 'd': {'a'}}
    assert cycles(graph) == [('a', 'b', 'c')]
    assert cycles({'a': {'b'}, 'b': set()}) == []


def test_gnc_core_module_imports_are_acyclic():
    graph = module_graph('gnc_core')
    assert 'gnc_core.detumble.simulate' in graph          # the graph was read at all
    found = cycles(graph)
    assert not found, 'import cycles in gnc_core: ' + '; '.join(' <-> '.join(c) for c in found)
