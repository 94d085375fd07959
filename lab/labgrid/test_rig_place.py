"""The acceptance run on a labgrid place: labgrid's pytest plugin (--lg-env) resolves the
place's NetworkSerialPort, and the rig runs a scenario against that port.

    pytest --lg-env lab/labgrid/env.yaml lab/labgrid/test_rig_place.py [--rig build/bin/rig]
"""
import json
import subprocess


def rig_port(resource):
    """The rig's --port for a labgrid NetworkSerialPort."""
    host = f"[{resource.host}]" if ":" in resource.host else resource.host  # IPv6 literal
    if resource.protocol == "rfc2217":
        return f"rfc2217://{host}:{resource.port}?baud={resource.speed}"
    if resource.protocol == "raw":
        return f"tcp://{host}:{resource.port}"  # a raw port cannot set the line: ser2net's config does
    raise ValueError(f"NetworkSerialPort protocol {resource.protocol!r}: the rig speaks rfc2217 and raw")


def test_scenario_passes_on_the_place(target, rig_options):
    port = target.get_resource("NetworkSerialPort")  # the place's port, as labgrid resolved it
    url = rig_port(port)
    cmd = [rig_options["rig"], "run", rig_options["scenario"], "--port", url, "--db", rig_options["db"], "--json"]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, f"{' '.join(cmd)} exited {done.returncode}:\n{done.stderr}"
    run = json.loads(done.stdout)["runs"][0]
    assert run["status"] == "passed", done.stderr
    assert run["port"] == url  # stored with the run: which place's port was tested
    failed = [m["name"] for m in run["metrics"] if m.get("pass") is False]
    assert not failed, f"criteria failed: {failed}"
