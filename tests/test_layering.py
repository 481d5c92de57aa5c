"""The packages import one way (docs/architecture.md, "Layering"): model <- hdl <- (sim, fpga)
<- tools and tests. Every import of every module is read with `ast`, those inside functions too,
and held to three rules: no module of model/, hdl/, sim/ or fpga/ imports against that order or
imports a test module; no import cycle among all the project's modules, tests included; no
module of the four takes a private name (leading underscore) from another top-level package.
Inside sim/ the same holds by role: sim.world (the robot in its arena) imports nothing of sim/
outside it, and the simulator (sim.world, the loop's modules at the top of sim/, sim.output) and
the backends (sim.backends) import none of the tools (sim.research, sim.verification,
sim.benchmarks); the research tools import neither of the other two."""

import ast
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
LAYERED = ("model", "hdl", "sim", "fpga")
TEST_PACKAGES = ("cocotb_tests", "tests")
# what each layered package may not import: everything above it
FORBIDDEN = {
    "model": {"hdl", "sim", "fpga", *TEST_PACKAGES},
    "hdl": {"sim", "fpga", *TEST_PACKAGES},
    "sim": set(TEST_PACKAGES),
    "fpga": set(TEST_PACKAGES),
}
# inside sim/: a module's role is its subpackage ("sim" for the loop's modules at the top of
# sim/, which make the simulator with sim.world and sim.output); python -m sim (sim.__main__) is
# the command line over all of it
SIM_TOOLS = {"sim.research", "sim.verification", "sim.benchmarks"}
SIM_FORBIDDEN = {
    "sim.world": {"sim", "sim.output", "sim.backends", "sim.__main__", *SIM_TOOLS},
    "sim": SIM_TOOLS,
    "sim.output": SIM_TOOLS,
    "sim.backends": SIM_TOOLS,
    "sim.research": {"sim.verification", "sim.benchmarks"},
}


def _module_name(path):
    parts = path.relative_to(REPO).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _sources(packages):
    return {_module_name(p): p for pkg in packages for p in sorted((REPO / pkg).rglob("*.py"))}


SOURCES = _sources(LAYERED + TEST_PACKAGES)
KNOWN = set(SOURCES)


def _private(name):
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def _is_test_module(name):
    parts = name.split(".")
    return parts[0] in TEST_PACKAGES or parts[-1].startswith("test_")


def _imports(module, source, *, package=False):
    """(line, imported module, name taken from it or None) for every import of a project module
    in ``source``, those inside functions too, relative imports resolved (``package``: the
    source is the module's __init__.py)."""
    parent = module if package else module.rpartition(".")[0]
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found += [(node.lineno, a.name, None) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = parent.split(".")[:len(parent.split(".")) - node.level + 1]
                base = ".".join(anchor + ([base] if base else []))
            for a in node.names:
                sub = f"{base}.{a.name}"
                found.append((node.lineno, sub, None) if sub in KNOWN
                             else (node.lineno, base, a.name))
    return sorted(f for f in found if f[1].split(".")[0] in LAYERED + TEST_PACKAGES)


ALL_IMPORTS = {m: _imports(m, p.read_text(), package=p.name == "__init__.py")
               for m, p in SOURCES.items()}
IMPORTS = {m: found for m, found in ALL_IMPORTS.items() if m.split(".")[0] in LAYERED}


def _sim_role(module):
    """The subpackage of a module of sim/, "sim" for the package and its top-level modules but
    sim.__main__, or None outside sim/."""
    parts = module.split(".")
    if parts[0] != "sim":
        return None
    if len(parts) > 1 and ((REPO / "sim" / parts[1]).is_dir() or parts[1] == "__main__"):
        return f"sim.{parts[1]}"
    return "sim"


def _where(module, line):
    return f"{SOURCES[module].relative_to(REPO)}:{line}"


def test_imports_run_one_way():
    wrong = sorted({f"{_where(m, line)} {m} imports {target}"
                    for m, found in IMPORTS.items() for line, target, _ in found
                    if target.split(".")[0] in FORBIDDEN[m.split(".")[0]]
                    or _is_test_module(target)})
    assert not wrong, "imports against model <- hdl <- (sim, fpga) <- tools:\n" + "\n".join(wrong)


def test_sim_imports_by_role():
    wrong = sorted({f"{_where(m, line)} {m} ({_sim_role(m)}) imports {target}"
                    for m, found in IMPORTS.items() for line, target, _ in found
                    if _sim_role(target) in SIM_FORBIDDEN.get(_sim_role(m), ())})
    assert not wrong, "imports against sim's roles:\n" + "\n".join(wrong)


def _cycles(edges):
    """The strongly connected components of more than one module (Tarjan), or of one module
    that imports itself."""
    index, low, stack, on_stack, out = {}, {}, [], set(), []

    def connect(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(edges.get(v, ())):
            if w not in index:
                connect(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while not component or component[-1] != v:
                component.append(stack.pop())
                on_stack.discard(component[-1])
            if len(component) > 1 or v in edges.get(v, ()):
                out.append(sorted(component))

    for v in sorted(edges):
        if v not in index:
            connect(v)
    return out


def test_no_import_cycle():
    """Imports inside functions count too: a cycle that a deferred import hides is still one."""
    edges = {m: {t for _, t, _ in found if t in SOURCES}
             for m, found in ALL_IMPORTS.items()}
    cycles = _cycles(edges)
    assert not cycles, "import cycles:\n" + "\n".join(" <-> ".join(c) for c in cycles)


def test_no_private_name_across_packages():
    wrong = []
    for m, found in IMPORTS.items():
        for line, target, name in found:
            crossing = target.split(".")[0] != m.split(".")[0]
            names = target.split(".")[1:] + ([name] if name else [])
            if crossing and any(_private(n) for n in names):
                wrong.append(f"{_where(m, line)} {m} imports {target}"
                             + (f".{name}" if name else ""))
    assert not wrong, "private names imported across packages:\n" + "\n".join(wrong)


def test_the_rules_see_what_they_must():
    """The reader finds an import in a function and resolves a relative one, also from a
    package's __init__; the cycle search finds a cycle and only that."""
    source = ("from .b import c\nfrom . import d\n"
              "def f():\n    from model import _x\n    import hdl.z\n")
    assert _imports("sim.a", source) == [(1, "sim.b", "c"), (2, "sim", "d"), (4, "model", "_x"),
                                         (5, "hdl.z", None)]
    assert _imports("hdl.link", "from .crc import crc32\n", package=True) == [
        (1, "hdl.link.crc", "crc32")]
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert _cycles({"a": {"b"}, "b": set(), "c": {"c"}}) == [["c"]]
    assert [_sim_role(m) for m in ("sim", "sim.loop", "sim.__main__", "sim.world.laser",
                                   "sim.research", "model.frame")] == [
        "sim", "sim", "sim.__main__", "sim.world", "sim.research", None]
    roles = {_sim_role(m) for m in SOURCES}
    assert set(SIM_FORBIDDEN) | {r for f in SIM_FORBIDDEN.values() for r in f} <= roles
