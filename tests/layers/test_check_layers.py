#!/usr/bin/python3
"""scripts/check-layers.py must reject what it exists to reject: each case builds a small tree in
a temporary directory and runs the script on it as CTest runs it on the repository."""

import os
import subprocess
import sys
import tempfile
import unittest

SCRIPT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "scripts", "check-layers.py")


def run(files):
    with tempfile.TemporaryDirectory() as root:
        for rel, text in files.items():
            path = os.path.join(root, rel)
            os.makedirs(os.path.dirname(path), exist_ok=True)
            with open(path, "w", encoding="utf-8") as fh:
                fh.write(text)
        p = subprocess.run([sys.executable, SCRIPT, root], capture_output=True, text=True)
        return p.returncode, p.stdout + p.stderr


# A tree that keeps the rule: core uses drivers, drivers uses the wire by its bare name, a test
# uses everything.
CLEAN = {
    "dsp-bridge/platform/dsp_types.h": "",
    "dsp-bridge/wire/wire.h": '#include "dsp_types.h"\n',
    "drivers/link.hpp": '#include "wire.h"\n',
    "rig/core/runner.cpp": '#include "drivers/link.hpp"\n',
    "reports/report.cpp": '#include "rig/db/view.hpp"\n',
    "rig/db/view.hpp": "",
    "tests/core/test.cpp": '#include "rig/core/runner.cpp"\n#include "helper.hpp"\n',
    "tests/core/helper.hpp": "",
}


class CheckLayers(unittest.TestCase):
    def rejects(self, extra, *needles):
        """The clean tree plus `extra` fails (exit 1) with each needle in the output."""
        rc, out = run({**CLEAN, **extra})
        self.assertEqual(rc, 1, out)
        for needle in needles:
            self.assertIn(needle, out)

    def test_clean_tree_passes(self):
        rc, out = run(CLEAN)
        self.assertEqual(rc, 0, out)
        self.assertIn("all in the allowed direction, no cycle", out)

    def test_upward_include_rejected_with_file_line_and_rule(self):
        self.rejects({"drivers/session.cpp": '// a comment\n#include "rig/core/runner.cpp"\n'},
                     'drivers/session.cpp:2: #include "rig/core/runner.cpp": drivers -> rig/core is not allowed '
                     '(drivers may include only dsp-bridge/platform, dsp-bridge/wire, hostio)')

    def test_reports_may_not_reach_core(self):
        self.rejects({"rig/core/scenario.hpp": "", "reports/trend.cpp": '#include "rig/core/scenario.hpp"\n'},
                     "reports/trend.cpp:1:", "reports -> rig/core is not allowed")

    def test_board_code_may_not_include_host_code(self):
        self.rejects({"dsp-bridge/wire/wire.c": '#include "wire.h"\n#include "drivers/link.hpp"\n'},
                     "dsp-bridge/wire/wire.c:2:", "dsp-bridge/wire -> drivers is not allowed")

    def test_cycle_between_folders_named(self):
        self.rejects({"dsp-bridge/wire/wire.c": '#include "drivers/link.hpp"\n'},
                     "cycle between modules: ", "dsp-bridge/wire -> drivers (dsp-bridge/wire/wire.c:1)",
                     "drivers -> dsp-bridge/wire (drivers/link.hpp:1)")

    def test_nothing_includes_tests(self):
        self.rejects({"rig/core/phase.cpp": '#include "tests/core/helper.hpp"\n'},
                     "rig/core/phase.cpp:1:", "nothing outside tests may include it")

    def test_reports_run_no_sql_and_read_no_toml(self):
        self.rejects({"reports/run.cpp": '#include <sqlite3.h>\n#include <toml++/toml.h>\n'
                                         'int f(Db& db) { return sqlite3_exec(db.handle(), "", 0, 0, 0); }\n'},
                     "reports/run.cpp:1: #include <sqlite3.h>: not in reports (the results database is rig/db's)",
                     "reports/run.cpp:2: #include <toml++/toml.h>: not in reports",
                     "reports/run.cpp:3: sqlite3_exec: reports render rig/db's RunView and run no SQL",
                     "reports/run.cpp:3: .handle(): reports render")

    def test_dotdot_and_unknown_headers_rejected(self):
        self.rejects({"rig/core/a.cpp": '#include "../db/view.hpp"\n#include "rig/core/nothere.hpp"\n'},
                     'rig/core/a.cpp:1: #include "../db/view.hpp": a module names headers by module path',
                     'rig/core/a.cpp:2: #include "rig/core/nothere.hpp": no such header in the tree')

    def test_doc_table_checked(self):
        table = subprocess.run([sys.executable, SCRIPT, "--markdown"], capture_output=True, text=True, check=True).stdout
        with tempfile.TemporaryDirectory() as d:
            doc = os.path.join(d, "arch.md")
            with open(doc, "w") as fh:
                fh.write("# x\n\n" + table + "\nmore\n")
            self.assertEqual(subprocess.run([sys.executable, SCRIPT, "--check-doc", doc], capture_output=True).returncode, 0)
            with open(doc, "w") as fh:
                fh.write("# x\n\n" + table.replace("`hostio`", "`rig/core`", 1))
            p = subprocess.run([sys.executable, SCRIPT, "--check-doc", doc], capture_output=True, text=True)
            self.assertEqual(p.returncode, 1)
            self.assertIn("the layer table differs", p.stdout)


if __name__ == "__main__":
    unittest.main()
