"""A real deformd for the Python tests: started on a free loopback port (--port-file), with the
flags a test needs, and stopped with SIGTERM (which must exit 0). Its folder (port file, log)
is removed after a clean exit and kept, named in the error, otherwise."""
import os
import shutil
import subprocess
import tempfile
import time

DEFORMD = os.environ["DEFORMD"]


class Deformd:
    """One deformd child process; `address` is 127.0.0.1:PORT once start() returned."""

    def __init__(self, *flags: str):
        self.flags = list(flags)
        self.dir = tempfile.mkdtemp(prefix="deform-py-")
        self.proc = None
        self.address = None

    def start(self) -> "Deformd":
        """Starts deformd and waits (up to 30 s) until it listens."""
        port_file = os.path.join(self.dir, "port")
        self.log = open(os.path.join(self.dir, "deformd.log"), "w")
        self.proc = subprocess.Popen(
            [DEFORMD, "--address", "127.0.0.1:0", "--port-file", port_file, "--threads", "1",
             "--metrics-address", "", *self.flags],
            stdout=self.log, stderr=subprocess.STDOUT)
        deadline = time.monotonic() + 30
        while not os.path.exists(port_file) or os.path.getsize(port_file) == 0:
            if self.proc.poll() is not None:
                raise AssertionError(f"deformd exited with {self.proc.returncode}: {self.log_text()}")
            if time.monotonic() > deadline:
                raise AssertionError("deformd did not listen within 30 s")
            time.sleep(0.01)
        with open(port_file) as f:
            self.address = f"127.0.0.1:{int(f.read())}"
        return self

    def log_text(self) -> str:
        """What deformd printed so far."""
        self.log.flush()
        with open(os.path.join(self.dir, "deformd.log")) as f:
            return f.read()

    def stop(self):
        """SIGTERM; raises when deformd does not exit 0."""
        self.proc.terminate()
        code = self.proc.wait(timeout=20)
        self.log.close()
        if code != 0:
            raise AssertionError(f"deformd exited with {code} on SIGTERM (log in {self.dir})")
        shutil.rmtree(self.dir, ignore_errors=True)
