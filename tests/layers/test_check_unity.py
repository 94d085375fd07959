#!/usr/bin/python3
"""scripts/check-unity.py must reject what a unity build would change: each case writes two small
sources of one target into a temporary directory and runs the script on them as CTest runs it on
the real targets."""

import os
import subprocess
import sys
import tempfile
import unittest

SCRIPT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "scripts", "check-unity.py")


def run(a, b):
    with tempfile.TemporaryDirectory() as root:
        paths = []
        for name, text in (("a.cpp", a), ("b.cpp", b)):
            path = os.path.join(root, name)
            with open(path, "w", encoding="utf-8") as fh:
                fh.write(text)
            paths.append(path)
        p = subprocess.run([sys.executable, SCRIPT, "t"] + paths, capture_output=True, text=True)
        return p.returncode, p.stdout + p.stderr


CLEAN_A = """#include <chrono>
namespace lib {
namespace {
using Clock = std::chrono::steady_clock;   // the same alias twice is one type
int scale(int x) { return 2 * x; }
}  // namespace
int api_a(int x) {
  using namespace std::chrono;             // inside a function: reaches nothing else
  return scale(x);
}
}  // namespace lib
namespace tool_a {
namespace {
using namespace lib;                       // in a namespace only this file opens
int run() { return api_a(1); }
}  // namespace
}  // namespace tool_a
"""
CLEAN_B = """#include <chrono>
namespace lib {
namespace {
using Clock = std::chrono::steady_clock;
int offset(int x) { return x + 1; }
const char* text = "namespace fake { using namespace lib; }";   // not code
}  // namespace
int api_b(int x) { return offset(x); }
}  // namespace lib
namespace tool_b {
namespace {
using namespace lib;
int run() { return api_b(1); }
}  // namespace
}  // namespace tool_b
"""


class CheckUnity(unittest.TestCase):
    def test_clean_sources_pass(self):
        rc, out = run(CLEAN_A, CLEAN_B)
        self.assertEqual(rc, 0, out)
        self.assertIn("2 sources", out)

    def test_helper_with_other_parameters_is_an_overload_hazard(self):
        rc, out = run(CLEAN_A, CLEAN_B.replace("int offset(int x)", "int scale(double x)").replace("offset(x)", "scale(x)"))
        self.assertEqual(rc, 1, out)
        self.assertIn("scale (namespace lib) is file-local and defined in more than one source", out)
        self.assertIn("a.cpp:5", out)
        self.assertIn("b.cpp:5", out)

    def test_static_function_counts_as_file_local(self):
        rc, out = run(CLEAN_A + "static int helper() { return 1; }\n", CLEAN_B + "static int helper() { return 2; }\n")
        self.assertEqual(rc, 1, out)
        self.assertIn("helper (namespace ::) is file-local", out)

    def test_a_macro_defined_in_two_sources_collides(self):
        rc, out = run("#define LANES 4\n" + CLEAN_A, "#define LANES 8\n" + CLEAN_B)
        self.assertEqual(rc, 1, out)
        self.assertIn("LANES (namespace ::)", out)

    def test_aliases_of_different_types_collide(self):
        rc, out = run(CLEAN_A, CLEAN_B.replace("using Clock = std::chrono::steady_clock;",
                                               "using Clock = std::chrono::system_clock;"))
        self.assertEqual(rc, 1, out)
        self.assertIn("Clock (namespace lib)", out)

    def test_directive_in_a_shared_namespace_reaches_the_next_file(self):
        rc, out = run(CLEAN_A.replace("int scale(int x)", "using namespace std::chrono;\nint scale(int x)"), CLEAN_B)
        self.assertEqual(rc, 1, out)
        self.assertIn("a.cpp:5: `using namespace std::chrono;` in namespace lib", out)

    def test_directive_at_file_scope_reaches_the_next_file(self):
        rc, out = run("using namespace std;\n" + CLEAN_A, CLEAN_B)
        self.assertEqual(rc, 1, out)
        self.assertIn("a.cpp:1: `using namespace std;` in namespace ::", out)


if __name__ == "__main__":
    unittest.main()
