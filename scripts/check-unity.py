#!/usr/bin/env python3
"""Checks that the sources of one unity-built target can share a translation unit unchanged.

A unity build (CMake UNITY_BUILD, docs/performance.md "Build and CI") compiles a target's .cpp
files as one source. What each file kept to itself then meets the others:

  - the anonymous namespaces of all files become one: two helpers with the same name are either a
    redefinition (a compile error) or, with different parameters, one overload set in which a
    call may silently pick the other file's helper;
  - a `using namespace` at namespace scope reaches every file after it.

This check fails on both, naming the files and lines, so the build never depends on either:
  1. a name defined file-locally (anonymous namespace, `static` at namespace scope, or a macro)
     in one source and defined at the same namespace in another source of the target;
  2. a using-directive at namespace scope, unless it sits inside a named namespace that only its
     own file opens (rig/cli: namespace rig_cmd_<name>).

Usage: check-unity.py TARGET FILE.cpp...   Exit 0 clean, 1 findings, 2 usage/tool error.
Needs Universal Ctags (`ctags`, Debian package universal-ctags).
"""
import collections
import re
import shutil
import subprocess
import sys


def strip_code(text):
    """Comments, string and character literals blanked (newlines kept), so braces and keywords
    inside them are not read as code."""
    out = []
    i, n = 0, len(text)
    while i < n:
        c = text[i]
        if text.startswith("//", i):
            j = text.find("\n", i)
            j = n if j < 0 else j
            i = j
        elif text.startswith("/*", i):
            j = text.find("*/", i + 2)
            j = n if j < 0 else j + 2
            out.append("\n" * text.count("\n", i, j))
            i = j
        elif text.startswith('R"', i):
            m = re.match(r'R"([^(\s]*)\(', text[i:])
            if not m:
                out.append(c)
                i += 1
                continue
            end = text.find(")" + m.group(1) + '"', i)
            end = n if end < 0 else end + len(m.group(1)) + 2
            out.append('""' + "\n" * text.count("\n", i, end))
            i = end
        elif c in "\"'":
            j = i + 1
            while j < n and text[j] != c:
                j += 2 if text[j] == "\\" else 1
            out.append(c + c)
            i = j + 1
        else:
            out.append(c)
            i += 1
    return "".join(out)


def namespaces_and_directives(path):
    """The named namespaces the file opens (full paths; an anonymous namespace is transparent, as
    all files' anonymous namespaces are one in a unity source), and each namespace-scope
    using-directive with its line and the path of the namespace it sits in."""
    code = strip_code(open(path, encoding="utf-8").read())
    opened = set()
    directives = []
    stack = []  # per open brace: namespace name, "" for an anonymous one, None for any other brace
    token = re.compile(r"namespace\s+([\w:]+)\s*\{|namespace\s*\{|using\s+namespace\s+([\w:]+)\s*;|[{}]")

    def path_of(names):
        return "::".join(n for n in names if n)

    for m in token.finditer(code):
        text = m.group(0)
        line = code.count("\n", 0, m.start()) + 1
        if text == "{":
            stack.append(None)
        elif text == "}":
            if stack:
                stack.pop()
        elif text.startswith("using"):
            if all(s is not None for s in stack):  # not inside a function, class or initialiser
                directives.append((line, m.group(2), path_of(stack)))
        elif m.group(1):
            stack.append(m.group(1))
            opened.add(path_of(stack))
        else:
            stack.append("")
    return opened, directives


def definitions(path):
    """(namespace, name, file_local, line, alias text) for every namespace-scope definition ctags
    finds."""
    out = subprocess.run(["ctags", "-f", "-", "--fields=+sKZn", "--c++-kinds=fvcstgud", "--extras=-q", path],
                         capture_output=True, text=True, check=True).stdout
    found = []
    for row in out.splitlines():
        parts = row.split("\t")
        name = parts[0]
        if name.startswith("__anon") or len(parts) < 4:
            continue
        scope_kind, scope, line, file_static = "", "", 0, False
        for field in parts[4:]:
            m = re.match(r"(?:scope:)?(namespace|class|struct|function|enum|union):(.*)", field)
            if m:
                scope_kind, scope = m.group(1), m.group(2)
            elif field.startswith("line:"):
                line = int(field[5:])
            elif field == "file:":
                file_static = True
        if scope_kind and scope_kind != "namespace":
            continue  # members and locals are the enclosing entity's business
        if parts[3] == "macro":
            scope, file_static = "", True  # a #define reaches the rest of the unity source
        components = scope.split("::") if scope else []
        in_anonymous = any(c.startswith("__anon") for c in components)
        namespace = "::".join(c for c in components if not c.startswith("__anon"))
        # A type alias declared twice as the same type text names the same type: C++ allows the
        # redeclaration and no overload set can form, so its text is part of its identity.
        typeref = next((f[len("typeref:"):] for f in parts[4:] if f.startswith("typeref:")), parts[2])
        same_text = typeref if parts[3] == "typedef" else None
        found.append((namespace, name, in_anonymous or file_static, line, same_text))
    return found


def main(argv):
    if len(argv) < 3:
        print(__doc__.strip().splitlines()[-2], file=sys.stderr)
        return 2
    if not shutil.which("ctags"):
        print("check-unity: ctags (Universal Ctags, Debian package universal-ctags) not found", file=sys.stderr)
        return 2
    target, files = argv[1], [f for f in argv[2:] if f.endswith((".cpp", ".cc", ".cxx"))]
    findings = []

    where = collections.defaultdict(list)  # (namespace, name) -> [(file, line, file_local)]
    for f in files:
        for namespace, name, local, line, alias_text in definitions(f):
            where[(namespace, name)].append((f, line, local, alias_text))
    for (namespace, name), places in sorted(where.items()):
        files_here = {p[0] for p in places}
        one_alias = all(p[3] is not None for p in places) and len({p[3] for p in places}) == 1
        if len(files_here) > 1 and any(p[2] for p in places) and not one_alias:
            at = ", ".join(f"{f}:{line}" for f, line, _, _ in places)
            findings.append(f"{name} (namespace {namespace or '::'}) is file-local and defined in more than one "
                            f"source: {at}; one unity source would make them one entity or one overload set")

    opened = {f: namespaces_and_directives(f) for f in files}
    for f in files:
        _, directives = opened[f]
        elsewhere = set().union(set(), *(opened[g][0] for g in files if g != f))
        for line, nominated, namespace in directives:
            if not namespace or namespace in elsewhere:
                findings.append(f"{f}:{line}: `using namespace {nominated};` in namespace {namespace or '::'}, which "
                                f"other sources of the target open too, reaches every source after it in the "
                                f"unity build; qualify the names, or put it inside a function or a namespace "
                                f"only this file opens")

    for x in findings:
        print(f"check-unity [{target}]: {x}")
    if not findings:
        print(f"check-unity [{target}]: {len(files)} sources, no file-local name defined twice, no "
              f"namespace-scope using-directive that reaches another source")
    return 1 if findings else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
