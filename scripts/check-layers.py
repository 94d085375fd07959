#!/usr/bin/python3
"""The layer rule: which folder's code may include which folder's headers.

Reads every `#include "..."` in the tree's C and C++ sources, maps the including file and the
included header to their modules (the folders of the table below), and fails on an include that
crosses the allowed direction, on a header it cannot find, and on any cycle between modules.
Each failure names file:line and the rule broken.

    scripts/check-layers.py [ROOT]            check the tree (default: this script's repository)
    scripts/check-layers.py --markdown        print the layer table docs/architecture.md carries
    scripts/check-layers.py --check-doc FILE  fail unless FILE holds that table, as printed

Exit status: 0 clean, 1 a rule broken (or the document out of date), 2 bad usage.
Debian's python3 and its standard library only. CTest runs it as `layers.include_direction`,
and `layers.rejects_forbidden` runs it on a small tree with forbidden includes that it must
reject (tests/layers/).
"""

import os
import re
import sys

# Module -> (what it is, the modules whose headers it may include directly). A module's own
# headers are always allowed. Lowest layer first; the order is also the table's order. The rule
# is per edge, as target_link_libraries is: what a module's dependency may include is not
# thereby open to the module itself. Each module's CMakeLists links exactly these targets.
LAYERS = [
    ("dsp-bridge/platform", "the one platform header (dsp_types.h)", []),
    ("dsp-bridge/c3x", "TMS320C3x float formats and arithmetic model (C89)", ["dsp-bridge/platform"]),
    ("dsp-bridge/wire", "framing, messages, the link's vocabulary (C89)", ["dsp-bridge/platform"]),
    ("dsp-bridge/filter", "the Kalman filter per arithmetic; host design and closed form",
     ["dsp-bridge/platform", "dsp-bridge/c3x"]),
    ("dsp-bridge/firmware", "the board main loop over a small HAL (C89)",
     ["dsp-bridge/platform", "dsp-bridge/wire", "dsp-bridge/filter"]),
    ("hostio", "host I/O: pty, raw tty, TCP", []),
    ("dsp-bridge/emulator", "vc33-emu: the firmware over a pty/TCP HAL",
     ["dsp-bridge/platform", "dsp-bridge/c3x", "dsp-bridge/wire", "dsp-bridge/filter",
      "dsp-bridge/firmware", "hostio"]),
    ("drivers", "the host side of the link: transports, LinkSession, typed board vocabulary",
     ["dsp-bridge/platform", "dsp-bridge/wire", "hostio"]),
    ("rig/support", "errors, exit codes, checked numbers, text, output files", []),
    ("rig/analysis", "records, ARMA, synthesis, Allan deviation, dynamics kernels",
     ["rig/support"]),
    ("rig/db", "the SQLite results database and the run view reports render",
     ["rig/support", "dsp-bridge/c3x"]),
    ("rig/core", "scenarios, metric registry, phases, scoring, run orchestration",
     ["rig/support", "rig/analysis", "rig/db", "drivers", "dsp-bridge/platform",
      "dsp-bridge/c3x", "dsp-bridge/filter"]),
    ("reports", "HTML/SVG/PDF reports of rig/db's run view",
     ["rig/support", "rig/db"]),
    ("rig/cli", "the rig executable: one cmd_*.cpp per command",
     ["rig/support", "rig/analysis", "rig/db", "rig/core", "reports", "drivers",
      "dsp-bridge/c3x"]),
]
# Tests and benchmarks may include any module (and their own helpers); nothing includes them.
CLIENTS = ["tests", "bench"]

# Libraries a module must not use even though the system include path offers them: the results
# database and the scenario format belong to rig/db and rig/core (and rig/analysis's model files);
# reports render rig/db's run view, drivers and the board side know nothing of either.
NO_DB_NO_TOML = [("sqlite3.h", "the results database is rig/db's"),
                 ("toml++/", "TOML files are read by rig/core and rig/analysis")]
FORBIDDEN_SYSTEM = {m: NO_DB_NO_TOML for m in
                    ["reports", "drivers", "hostio", "dsp-bridge/platform", "dsp-bridge/c3x", "dsp-bridge/wire",
                     "dsp-bridge/filter", "dsp-bridge/firmware", "dsp-bridge/emulator", "rig/support"]}
# Text a module must not contain: reports run no SQL of their own (no sqlite3_* call, no
# ResultsDb::handle()).
FORBIDDEN_TEXT = {"reports": [(re.compile(r"\bsqlite3_\w+|\.handle\(\)|->handle\(\)"),
                               "reports render rig/db's RunView and run no SQL")]}
SYSTEM_INCLUDE = re.compile(r'^\s*#\s*include\s*<([^>]+)>')

SOURCE_SUFFIXES = (".c", ".h", ".cpp", ".hpp", ".cc", ".inc")
SKIP_DIRS = {".git", ".ci"}
INCLUDE = re.compile(r'^\s*#\s*include\s*"([^"]+)"')


def module_of(rel):
    """The module a repository-relative path belongs to, or None outside every module."""
    parts = rel.split("/")
    if parts[0] in CLIENTS:
        return parts[0]
    for name, _, _ in LAYERS:
        n = name.split("/")
        if parts[:len(n)] == n and len(parts) > len(n):
            return name
    return None


def allowed(src, dst):
    if src == dst or src in CLIENTS:
        return True
    if dst in CLIENTS:
        return False
    return dst in dict((n, d) for n, _, d in LAYERS)[src]


def source_files(root):
    for top, dirs, files in os.walk(root):
        dirs[:] = sorted(d for d in dirs if d not in SKIP_DIRS and not d.startswith("build")
                         and not (top == root and d.startswith(".")))
        for f in sorted(files):
            if f.endswith(SOURCE_SUFFIXES):
                yield os.path.relpath(os.path.join(top, f), root).replace(os.sep, "/")


def resolve(root, rel, target, by_name):
    """The repository-relative header `#include "target"` in file `rel` names, or an error text.
    Searched as the compiler does with this build's include paths: beside the including file,
    then from the source root (module-qualified names such as "rig/db/run_view.hpp"), then a
    bare name among the headers of the directories the dsp-bridge and test targets export."""
    here = os.path.dirname(rel)
    cand = os.path.normpath(os.path.join(here, target)).replace(os.sep, "/")
    if not cand.startswith("..") and os.path.isfile(os.path.join(root, cand)):
        return cand, None
    if os.path.isfile(os.path.join(root, target)):
        return os.path.normpath(target).replace(os.sep, "/"), None
    if "/" not in target:
        hits = by_name.get(target, [])
        if len(hits) == 1:
            return hits[0], None
        if len(hits) > 1:
            return None, "ambiguous bare include: %s are all named %s" % (", ".join(hits), target)
    return None, "no such header in the tree"


def check(root):
    files = list(source_files(root))
    by_name = {}
    for f in files:
        # Bare names resolve only into dsp-bridge (its targets export their own folders).
        if f.startswith("dsp-bridge/"):
            by_name.setdefault(os.path.basename(f), []).append(f)
    problems = []
    edges = {}   # (src module, dst module) -> first "file:line"
    for rel in files:
        src = module_of(rel)
        if src is None:
            continue
        with open(os.path.join(root, rel), encoding="utf-8", errors="replace") as fh:
            for lineno, line in enumerate(fh, 1):
                for pattern, why in FORBIDDEN_TEXT.get(src, []):
                    for hit in pattern.finditer(line):
                        problems.append("%s:%d: %s: %s" % (rel, lineno, hit.group(0), why))
                sm = SYSTEM_INCLUDE.match(line)
                if sm:
                    for prefix, why in FORBIDDEN_SYSTEM.get(src, []):
                        if sm.group(1).startswith(prefix):
                            problems.append("%s:%d: #include <%s>: not in %s (%s)" % (rel, lineno, sm.group(1), src, why))
                m = INCLUDE.match(line)
                if not m:
                    continue
                target = m.group(1)
                where = "%s:%d" % (rel, lineno)
                if ".." in target.split("/") and src not in CLIENTS:
                    problems.append('%s: #include "%s": a module names headers by module path, '
                                    'never with ".."' % (where, target))
                    continue
                dst_path, err = resolve(root, rel, target, by_name)
                if err:
                    problems.append('%s: #include "%s": %s' % (where, target, err))
                    continue
                dst = module_of(dst_path)
                if dst is None:
                    problems.append('%s: #include "%s": %s is outside every module of the layer table'
                                    % (where, target, dst_path))
                    continue
                if not allowed(src, dst):
                    if dst in CLIENTS:
                        why = "nothing outside %s may include it" % dst
                    else:
                        deps = dict((n, d) for n, _, d in LAYERS)[src]
                        why = "%s may include only %s" % (src, ", ".join(deps) if deps else "itself")
                    problems.append('%s: #include "%s": %s -> %s is not allowed (%s)'
                                    % (where, target, src, dst, why))
                if src != dst:
                    edges.setdefault((src, dst), where)
    problems += cycles(edges)
    return problems, edges


def cycles(edges):
    """A cycle between modules, found on the include graph as it is (so a wrong table cannot hide
    one), each named with an include that makes each step."""
    graph = {}
    for (a, b) in edges:
        graph.setdefault(a, []).append(b)
    out, seen, state = [], set(), {}

    def visit(node, stack):
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph.get(node, [])):
            if state.get(nxt) == 1:
                loop = stack[stack.index(nxt):] + [nxt]
                key = frozenset(loop)
                if key not in seen:
                    seen.add(key)
                    steps = ["%s -> %s (%s)" % (loop[i], loop[i + 1], edges[(loop[i], loop[i + 1])])
                             for i in range(len(loop) - 1)]
                    out.append("cycle between modules: " + "; ".join(steps))
            elif state.get(nxt) is None:
                visit(nxt, stack)
        stack.pop()
        state[node] = 2

    for node in sorted(graph):
        if state.get(node) is None:
            visit(node, [])
    return out


def markdown():
    rows = ["| module | what | may include |", "|---|---|---|"]
    for name, what, deps in LAYERS:
        rows.append("| `%s/` | %s | %s |" % (name, what, ", ".join("`%s`" % d for d in deps) or "nothing"))
    rows.append("| `tests/`, `bench/` | test and benchmark programs | any module; nothing includes them |")
    return "\n".join(rows) + "\n"


def main(argv):
    args = argv[1:]
    if args[:1] == ["--markdown"]:
        sys.stdout.write(markdown())
        return 0
    if args[:1] == ["--check-doc"] and len(args) == 2:
        with open(args[1], encoding="utf-8") as fh:
            text = fh.read()
        if markdown() not in text:
            print("%s: the layer table differs from scripts/check-layers.py's LAYERS; "
                  "paste the output of `scripts/check-layers.py --markdown`" % args[1])
            return 1
        print("%s: layer table matches" % args[1])
        return 0
    if len(args) > 1 or (args and args[0].startswith("-")):
        sys.stderr.write(__doc__)
        return 2
    root = os.path.abspath(args[0]) if args else os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    problems, edges = check(root)
    for p in problems:
        print(p)
    if problems:
        print("check-layers: %d problem(s); the rule is LAYERS in scripts/check-layers.py "
              "(docs/architecture.md)" % len(problems))
        return 1
    print("check-layers: %d module edges, all in the allowed direction, no cycle" % len(edges))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
