"""Run a child Python process until it reports a line, then kill it with SIGKILL: the
tests that show a killed writer (QGIS or the measurement store) loses nothing it
confirmed."""
import os
import signal
import subprocess
import sys


def child_env(**extra):
    """The test's environment with its import path, so the child imports ``threeline``."""
    env = dict(os.environ, **extra)
    env["PYTHONPATH"] = os.pathsep.join(p for p in sys.path if p)
    return env


def kill_after_line(args, marker, env):
    """Start ``args``, read its stdout until a line starting with ``marker``, SIGKILL it
    and return that line (stripped). Raises ``RuntimeError`` with the child's stderr if it
    ends before printing the marker."""
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    try:
        line = ""
        while not line.startswith(marker):
            line = proc.stdout.readline()
            if not line and proc.poll() is not None:
                raise RuntimeError("the child process ended before %r: %s" % (marker, proc.stderr.read()[-3000:]))
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(30)
    finally:
        if proc.poll() is None:
            proc.kill()
        for pipe in (proc.stdout, proc.stderr):
            if pipe is not None:
                pipe.close()
    if proc.returncode != -signal.SIGKILL:
        raise RuntimeError("the child process was not killed (exit %s)" % proc.returncode)
    return line.strip()
