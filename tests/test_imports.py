"""The package's modules import each other without a cycle (module-level imports; an import
inside a function runs only when called and is left out), and the layers keep their order: the
traced simulation (``swarmjax.sim``) and the reference import no other layer, anywhere."""

import ast
import os

PACKAGE = os.path.join(os.path.dirname(__file__), "..", "swarmjax")


def module_imports(anywhere: bool = False):
  """{module: set of swarmjax modules it imports at module level (``anywhere``: also inside
  functions)}."""
  graph = {}
  for folder, _, files in os.walk(PACKAGE):
    for name in files:
      if not name.endswith(".py"):
        continue
      path = os.path.join(folder, name)
      rel = os.path.relpath(path, os.path.dirname(PACKAGE))[:-3].replace(os.sep, ".")
      module = rel[:-len(".__init__")] if rel.endswith(".__init__") else rel
      found = set()
      tree = ast.parse(open(path).read())
      for node in (ast.walk(tree) if anywhere else tree.body):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
          if node.module == "swarmjax":
            found |= {f"swarmjax.{a.name}" for a in node.names}
          elif node.module.startswith("swarmjax."):
            found.add(node.module)
        elif isinstance(node, ast.Import):
          found |= {a.name for a in node.names if a.name.startswith("swarmjax.")}
      graph[module] = found
  return graph


def cycle(graph):
  """One import cycle as a list of modules, or None."""
  state = {}

  def visit(node, path):
    state[node] = "open"
    for nxt in sorted(graph.get(node, ())):
      if nxt not in graph:
        continue
      if state.get(nxt) == "open":
        return path[path.index(nxt):] + [nxt]
      if nxt not in state:
        found = visit(nxt, path + [nxt])
        if found:
          return found
    state[node] = "done"
    return None

  for node in sorted(graph):
    if node not in state:
      found = visit(node, [node])
      if found:
        return found
  return None


def test_the_cycle_finder_finds_one():
  assert cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
  assert cycle({"a": {"b"}, "b": set()}) is None


def test_no_import_cycle_in_the_package():
  graph = module_imports()
  assert "swarmjax.sim.controller" in graph["swarmjax.runs.schema"]
  found = cycle({m: d - {m} for m, d in graph.items() if m != "swarmjax"})
  assert found is None, " -> ".join(found)


# The layers a layer may import, besides itself and the shared modules.
SHARED = {"swarmjax", "swarmjax._env", "swarmjax.checks"}
LAYERS = {"sim": set(), "reference": {"sim"}}


def layer(module: str) -> str:
  return module.split(".")[1] if module.count(".") else ""


def layer_violations(graph) -> list:
  """(module, imported module) pairs where a layer of LAYERS imports a layer it may not."""
  out = []
  for module, imported in sorted(graph.items()):
    if layer(module) in LAYERS:
      allowed = LAYERS[layer(module)] | {layer(module)}
      out += [(module, m) for m in sorted(imported - SHARED) if layer(m) not in allowed]
  return out


def test_the_simulation_imports_no_other_layer():
  graph = module_imports(anywhere=True)
  assert "swarmjax.sim.trial" in graph and "swarmjax.reference.numpy_sim" in graph
  assert layer_violations(graph) == []


def test_the_layer_check_finds_a_wrong_import():
  graph = {"swarmjax.sim.trial": {"swarmjax.sim.world", "swarmjax.checks"},
           "swarmjax.sim.batch": {"swarmjax.runs.schema"},
           "swarmjax.runs.sweep": {"swarmjax.sim.batch", "swarmjax.analysis.summary"}}
  assert layer_violations(graph) == [("swarmjax.sim.batch", "swarmjax.runs.schema")]
