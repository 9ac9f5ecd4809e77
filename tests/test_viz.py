"""Meshcat: the viewer's server address and its exposure warnings. Servers here listen on
loopback only, on ports the system picks (``--port 0``)."""

import signal
import subprocess
import sys
import time

import pytest
from helpers_cli import listening_addresses

# --------------------------------------------------------------------------- bad input and faults


def test_cell_view_serves_on_loopback_only():
    proc = subprocess.Popen(
        [sys.executable, "-m", "planning.cli.cell_view", "--port", "0"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
    )
    try:
        url = ""
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            line = proc.stdout.readline()
            if "serving the cell at" in line:
                url = line.split(" at ")[1].split()[0]
                break
            if not line and proc.poll() is not None:
                break
        assert url.startswith("http://127.0.0.1:"), url
        port = int(url.rsplit(":", 1)[1].strip("/"))
        assert listening_addresses(port, proc.pid) == {"127.0.0.1"}
    finally:
        proc.send_signal(signal.SIGINT)
        proc.communicate(timeout=60)  # waits, and closes its output pipe


def test_start_meshcat_warns_when_exposed(capsys):
    from planning.cell.viz import start_meshcat

    local = start_meshcat(port=0)
    assert local.port() > 0 and listening_addresses(local.port()) == {"127.0.0.1"}
    assert capsys.readouterr().err == ""
    # An address beyond loopback is warned about before the server binds: TEST-NET-1's
    # 192.0.2.123 is no address of this machine, so the bind then fails and nothing listens.
    with pytest.raises(RuntimeError, match="websocket port"):
        start_meshcat("192.0.2.123", port=0)
    assert "reachable from other machines" in capsys.readouterr().err
    del local
    with pytest.raises(ValueError, match="give one from 1024 to 65535"):
        start_meshcat(port=80)  # Drake would end the process


@pytest.mark.parametrize(
    "argv, words",
    [
        (["--port", "-1", "--html", "x.html"], "give a port from 1024 to 65535"),
        (["--port", "x", "--html", "x.html"], "'x' is not a port number"),
        (["--port", "70000", "--html", "x.html"], "give a port from 1024 to 65535"),
        (["--port", "1", "--html", "x.html"], "Meshcat takes no privileged port"),
        (["--port", "1023", "--html", "x.html"], "give a port from 1024 to 65535"),
        (["--host", "256.1.1.1", "--html", "x.html"], "'256.1.1.1' is not a valid IP address"),
        (["--host", "no-such-host.invalid", "--html", "x.html"], "cannot resolve host 'no-such-host.invalid'"),
    ],
)
def test_cell_view_checks_its_server_address(argv, words, capsys):
    from planning.cli.cell_view import main

    try:
        code = main(argv)
    except SystemExit as exit_:  # argparse's refusal
        code = exit_.code
    said = capsys.readouterr().err
    assert code == 2 and words in said and "Traceback" not in said
