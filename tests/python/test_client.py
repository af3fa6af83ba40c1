"""The Python client (deformclient, as installed) against real deformd processes started here
on free loopback ports: one-shot and session calls, Draco Edit streams decoded into the exact
grid state (checked against every frame's checksum and against a raw stream), errors, and TLS,
mutual TLS and bearer tokens with certificates made here by openssl."""
import os
import shutil
import subprocess
import sys
import tempfile
import unittest

import numpy as np

import deformclient
from deformclient import Client, DeformError, load_scenario, translation
from deformd_process import Deformd

SHARED = os.environ.get("DEFORM_SHARED_DIR", "")
EXAMPLES = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "client", "python",
                        "examples")
KNIGHT = os.path.join(SHARED, "scenarios", "knight-dance.json")
# The groups of write_bar's strip: its left end held, its right end dragged.
BAR_GROUPS = [("left", "fixed", [0, 11]), ("right", "handle", [10, 21])]


def bar_mesh(folder):
    """write_bar's strip as folder/bar.obj; returns the path."""
    path = os.path.join(folder, "bar.obj")
    write_bar(path)
    return path


def write_bar(path, rows=2, columns=10, extra_grid=0):
    """A strip of 1 x `columns` quads along x as OBJ: vertices 0..columns (bottom row) and
    columns+1..2 columns+1 (top row). With extra_grid = k, a separate k x k vertex grid far
    away follows (vertices from 2 (columns + 1) on), to be held fixed: frames then change only
    the strip's vertices."""
    with open(path, "w") as f:
        for j in range(rows):
            for i in range(columns + 1):
                f.write(f"v {i * 0.1} {j * 0.1} 0\n")
        for i in range(columns):
            a, b, c, d = i + 1, i + 2, i + columns + 3, i + columns + 2
            f.write(f"f {a} {b} {c}\nf {a} {c} {d}\n")
        base = rows * (columns + 1)
        for j in range(extra_grid):
            for i in range(extra_grid):
                f.write(f"v {5 + i * 0.1} {j * 0.1} 0\n")
        for j in range(extra_grid - 1):
            for i in range(extra_grid - 1):
                a = base + j * extra_grid + i + 1
                f.write(f"f {a} {a + 1} {a + extra_grid + 1}\nf {a} {a + extra_grid + 1} {a + extra_grid}\n")


class PlainServer(unittest.TestCase):
    """A deformd without TLS or tokens, splitting Draco frames into parts of 64 vertices (so
    that the decoder's parts path runs on small meshes)."""

    @classmethod
    def setUpClass(cls):
        cls.server = Deformd("--frame-part-vertices", "64").start()
        cls.address = cls.server.address
        cls.dir = cls.server.dir
        cls.mesh = bar_mesh(cls.dir)
        cls.groups = BAR_GROUPS

    @classmethod
    def tearDownClass(cls):
        cls.server.stop()

    def test_the_installed_package_is_tested(self):
        # The ctest registration installs client/python into a folder and names it here: the
        # package and its extension must come from there, not from the source tree.
        installed = os.environ.get("DEFORM_PYTHON_INSTALLED")
        if not installed:
            self.skipTest("not run from the installed package (ctest sets DEFORM_PYTHON_INSTALLED)")
        root = os.path.realpath(installed)
        self.assertTrue(os.path.realpath(deformclient.__file__).startswith(root + os.sep))
        self.assertTrue(os.path.realpath(deformclient.frames._codec.__file__).startswith(root + os.sep))

    def test_health_and_info(self):
        with Client(self.address) as c:
            self.assertEqual(c.health(), "serving")
            info = c.info()
        self.assertEqual(info.draco_version, deformclient.frames._codec.draco_version())
        self.assertGreater(info.max_message_bytes, 0)
        self.assertEqual(info.solver_threads, 1)

    def test_methods_listed_as_records(self):
        with Client(self.address) as c:
            methods = {m.name: m for m in c.methods()}
        self.assertIn("arap", methods)
        self.assertTrue(methods["arap"].iterative)
        self.assertEqual(methods["laplacian"].controls, "vertices")
        options = {o.name: o for o in methods["laplacian"].options}
        self.assertIn("cotan", options["weights"].choices)

    def test_one_shot_deform_gives_numpy_positions(self):
        with Client(self.address) as c:
            r = c.deform(self.mesh, self.groups, {"right": translation(0.0, 0.2, 0.0)}, method="laplacian")
        self.assertIsInstance(r.positions, np.ndarray)
        self.assertEqual(r.positions.shape, (22, 3))
        self.assertEqual(r.positions.dtype, np.float64)
        self.assertAlmostEqual(r.positions[10, 1], 0.2, places=9)
        self.assertAlmostEqual(r.positions[0, 1], 0.0, places=9)
        self.assertGreater(r.positions[5, 1], 0.01)  # the middle followed
        self.assertEqual(r.mesh, b"")
        self.assertGreaterEqual(r.stats.solve_ms, 0.0)

    def test_explicit_positions_and_the_mesh_file(self):
        targets = {"right": np.array([[1.0, 0.3, 0.0], [1.0, 0.4, 0.0]])}
        with Client(self.address) as c:
            r = c.deform(self.mesh, self.groups, targets, method="laplacian", output_format="obj")
        np.testing.assert_allclose(r.positions[[10, 21]], targets["right"], atol=1e-9)
        lines = r.mesh.decode().splitlines()
        self.assertEqual(sum(1 for s in lines if s.startswith("v ")), 22)
        self.assertEqual(sum(1 for s in lines if s.startswith("f ")), 20)

    def test_session_records_name_enums(self):
        with Client(self.address) as c:
            r = c.create_session(self.mesh, method="laplacian", groups=self.groups)
            self.assertEqual(r.vertex_count, 22)
            self.assertEqual(r.method, "laplacian")
            info = c.session(r.session_id)
            self.assertEqual(info.state, "factorized")
            self.assertEqual([(g.name, g.role) for g in info.groups], [("left", "fixed"), ("right", "handle")])
            self.assertIn(r.session_id, [s.session_id for s in c.sessions()])
            c.close_session(r.session_id)
            with self.assertRaises(DeformError) as ctx:
                c.session(r.session_id)
            self.assertEqual(ctx.exception.code, "NOT_FOUND")

    def test_draco_stream_holds_the_servers_exact_state(self):
        # A smooth drag of the knight with a linear method: dense deltas (in parts) and, when
        # the drag extrapolates well, predicted ones; every frame's checksum must equal the
        # checksum of the state decoded here, and a raw stream attached afterwards must start
        # from the same integers.
        if not os.path.exists(KNIGHT):
            self.skipTest(f"{KNIGHT} is absent")
        scenario = load_scenario(KNIGHT)
        self.assertEqual(scenario.mesh, os.path.join(os.path.abspath(SHARED), "meshes", "knight.off"))
        with Client(self.address) as c:
            r = c.create_session(scenario.mesh, method="laplacian", groups=scenario.groups)
            self.assertEqual(r.vertex_count, scenario.vertices)
            with c.edit(r.session_id) as e:
                self.assertEqual(e.attached.codec, "draco")
                frames = [e.update(targets) for targets in scenario.frames[:40]]
                final = e.state.copy()
                self.assertEqual(e.checksum_failures, 0)
            self.assertTrue(all(f.checksum_ok for f in frames))
            self.assertEqual(frames[-1].checksum, deformclient.GridState.checksum_of(final))
            # (The keyframe may come before the first update's frame; the repair test decodes one.)
            self.assertTrue({f.kind for f in frames} & {"delta_dense", "delta_sparse"})
            self.assertGreater(max(f.parts for f in frames), 1)
            bits = 8 * frames[-1].payload_bytes / frames[-1].vertex_count
            self.assertLess(bits, 32 * 3)  # compressed, not raw float32
            np.testing.assert_allclose(frames[-1].positions, e.grid.origin + e.grid.step * final)
            raw = c.edit(r.session_id, codec="raw")
            try:
                first = raw.read()  # the session's current state as a keyframe
            finally:
                raw.cancel()
            self.assertEqual(first.codec, "raw_float32")
            self.assertTrue(first.checksum_ok)
            np.testing.assert_array_equal(first.state, final)
            c.close_session(r.session_id)

    def test_a_simulated_session_steps_by_itself_and_obeys_its_controls(self):
        # shape_matching: attached paused, each step() is exactly one frame of 1/60 s; resumed,
        # frames come unasked; reset puts every point back at rest.
        with Client(self.address) as c:
            r = c.create_session(self.mesh, method="shape_matching", groups=self.groups)
            rest = None
            with c.edit(r.session_id, paused=True) as e:
                rest = e.read().positions.copy()  # the attach frame: the body at rest
                e.update({"right": translation(0, 0.5, 0)})
                for k in range(1, 4):
                    e.step()
                    f = e.read(timeout=10)
                    while f.stats.simulated_frames == 0:  # the update's own frame
                        f = e.read(timeout=10)
                    self.assertEqual(f.stats.simulated_frames, 1)
                    self.assertAlmostEqual(f.stats.simulated_seconds, k / 60, places=12)
                self.assertEqual(c.session(r.session_id).simulation.clock, "paused")
                e.resume()
                seen = [e.read(timeout=10).stats.simulated_seconds for _ in range(10)]
                self.assertGreater(seen[-1], 3 / 60)  # frames arrived without updates
                self.assertEqual(c.session(r.session_id).simulation.clock, "running")
                e.reset()
                f = e.read(timeout=10)
                while f.stats.simulated_seconds != 0:
                    f = e.read(timeout=10)
                np.testing.assert_allclose(f.positions, rest, atol=e.grid.step)
            c.close_session(r.session_id)

    def test_sparse_and_predicted_deltas(self):
        # The strip moves at constant speed while a separate fixed grid holds still: only the
        # strip's vertices change (sparse deltas), and a linear method's constant-speed motion
        # extrapolates exactly (predicted deltas, empty when nothing else changed).
        mesh = os.path.join(self.dir, "strip-and-grid.obj")
        write_bar(mesh, extra_grid=20)
        groups = [("left", "fixed", [0, 11]), ("right", "handle", [10, 21]),
                  ("grid", "fixed", list(range(22, 422)))]
        with Client(self.address) as c:
            r = c.create_session(mesh, method="laplacian", groups=groups)
            with c.edit(r.session_id) as e:
                frames = [e.update({"right": translation(0.0, 0.01 * k, 0.0)}) for k in range(1, 13)]
                self.assertEqual(e.checksum_failures, 0)
            c.close_session(r.session_id)
        self.assertTrue(all(f.checksum_ok for f in frames))
        self.assertIn("delta_sparse", {f.kind for f in frames})
        self.assertTrue(any(f.prediction_frame_id for f in frames))
        np.testing.assert_array_equal(frames[-1].state[22:], frames[0].state[22:])
        self.assertAlmostEqual(frames[-1].positions[21, 1], 0.1 + 0.12, delta=frames[-1].step)

    def test_a_wrong_state_is_caught_and_repaired(self):
        # As EditClient::corrupt_state_for_testing: the frames the client keeps as delta bases
        # are off by one; the next delta fails its checksum, update() asks for a keyframe and
        # returns it, with the exact state.
        with Client(self.address) as c:
            r = c.create_session(self.mesh, method="laplacian", groups=self.groups)
            with c.edit(r.session_id) as e:
                e.update({"right": translation(0.0, 0.05, 0.0)})
                grid = e.grid
                for frame_id, state in list(grid._history.items()):
                    wrong = state.copy()
                    wrong[5, 1] += 1
                    grid._history[frame_id] = wrong
                good = e.update({"right": translation(0.0, 0.06, 0.0)})
                self.assertEqual(e.checksum_failures, 1)
                self.assertEqual(good.kind, "keyframe")
                self.assertTrue(good.checksum_ok)
                self.assertEqual(e.grid.checksum(), good.checksum)
            c.close_session(r.session_id)

    def test_an_error_in_an_edit_block_is_raised_once(self):
        with Client(self.address) as c:
            r = c.create_session(self.mesh, method="laplacian", groups=self.groups)
            with self.assertRaises(DeformError) as ctx:
                with c.edit(r.session_id) as e:
                    e.update({"nosuch": translation(0.0, 0.1, 0.0)})
            self.assertEqual(ctx.exception.code, "NOT_FOUND")
            self.assertIn("nosuch", ctx.exception.message)
            # Raised by __exit__ again, the second error would carry the first as its context.
            self.assertNotIsInstance(ctx.exception.__context__, DeformError)
            # An error of the caller's own passes through unchanged, and the stream is cancelled.
            with self.assertRaises(ZeroDivisionError):
                with c.edit(r.session_id) as e:
                    e.update({"right": translation(0.0, 0.1, 0.0)})
                    1 / 0
            with c.edit(r.session_id) as e:  # the session takes a new stream
                self.assertTrue(e.update({"right": translation(0.0, 0.1, 0.0)}).checksum_ok)
            c.close_session(r.session_id)

    def test_refinement_frames_until_a_read_times_out(self):
        # ARAP at one iteration per drag frame: once the updates stop, the server refines
        # (frames flagged refinement, handles at rest) until it converges, then sends nothing.
        with Client(self.address) as c:
            r = c.create_session(self.mesh, method="arap", groups=self.groups)
            with c.edit(r.session_id, iterations=1) as e:
                first = e.update({"right": translation(0.0, 0.3, 0.0)}, timeout=10)
                refinements = []
                with self.assertRaises(TimeoutError):
                    while len(refinements) < 1000:
                        refinements.append(e.read(timeout=1.5))  # generous: a loaded machine
            c.close_session(r.session_id)
        self.assertGreater(len(refinements), 0)
        self.assertTrue(all(f.refinement and f.checksum_ok for f in refinements))
        self.assertGreater(refinements[-1].stats.iterations, 0)
        self.assertLessEqual(refinements[-1].stats.energy, refinements[0].stats.energy)
        self.assertEqual(refinements[0].sequence, first.sequence)  # the same targets

    def test_a_new_stream_resumes_from_the_last_state(self):
        with Client(self.address) as c:
            r = c.create_session(self.mesh, method="laplacian", groups=self.groups)
            with c.edit(r.session_id) as e:
                for k in range(1, 4):
                    e.update({"right": translation(0.0, 0.01 * k, 0.0)})
                point = e.resume_point()
            with c.edit(r.session_id, resume=point) as e:
                self.assertTrue(e.attached.resumed)
                self.assertEqual(e.attached.last_sequence, 3)
                frame = e.update({"right": translation(0.0, 0.05, 0.0)})
                self.assertNotEqual(frame.kind, "keyframe")  # a delta to the state held here
                self.assertEqual(frame.base_frame_id, point[0])
                self.assertTrue(frame.checksum_ok)
            wrong = point[1].copy()
            wrong[0, 0] += 1
            with c.edit(r.session_id, resume=(point[0], wrong)) as e:
                self.assertFalse(e.attached.resumed)  # the checksum differs: start afresh
                self.assertTrue(e.update({"right": translation(0.0, 0.06, 0.0)}).checksum_ok)
            c.close_session(r.session_id)

    def test_errors_carry_status_code_names(self):
        with Client(self.address) as c:
            with self.assertRaises(DeformError) as ctx:
                c.session("no-such-session")
            self.assertEqual(ctx.exception.code, "NOT_FOUND")
            with self.assertRaises(DeformError) as ctx:
                c.deform(self.mesh, [("left", "fixed", [0, 99])], {}, method="laplacian")
            self.assertEqual(ctx.exception.code, "INVALID_ARGUMENT")
            self.assertIn("99", ctx.exception.message)
            with self.assertRaises(DeformError) as ctx:
                c.edit("no-such-session")
            self.assertEqual(ctx.exception.code, "NOT_FOUND")

    def test_examples_run_as_written(self):
        if not os.path.exists(KNIGHT):
            self.skipTest(f"{KNIGHT} is absent")
        out = os.path.join(self.dir, "knight.obj")
        run = subprocess.run([sys.executable, os.path.join(EXAMPLES, "deform_once.py"), KNIGHT,
                              "--server", self.address, "--method", "laplacian", "--out", out],
                             capture_output=True, text=True, timeout=60)
        self.assertEqual(run.returncode, 0, run.stderr)
        with open(out) as f:
            lines = f.read().splitlines()
        self.assertEqual(sum(1 for s in lines if s.startswith("v ")), 502)
        self.assertGreater(sum(1 for s in lines if s.startswith("f ")), 0)
        run = subprocess.run([sys.executable, os.path.join(EXAMPLES, "edit_stream.py"), KNIGHT,
                              "--server", self.address, "--method", "laplacian", "--frames", "20"],
                             capture_output=True, text=True, timeout=60)
        self.assertEqual(run.returncode, 0, run.stderr)
        self.assertIn("20 frames, state exact", run.stdout)


def make_certificates(folder):
    """A CA, a server certificate for the name deformd.test only (so that reaching 127.0.0.1
    needs tls_server_name) and a client certificate with common name client1, all signed by
    the CA (EC keys: quick to make)."""
    script = """
set -e
key() { openssl genpkey -algorithm EC -pkeyopt ec_paramgen_curve:prime256v1 -out "$1"; }
key ca.key
openssl req -x509 -new -key ca.key -out ca.pem -days 2 -subj /CN=deform-test-ca
key server.key
openssl req -new -key server.key -out server.csr -subj /CN=deformd.test
printf 'subjectAltName=DNS:deformd.test' > san.ext
openssl x509 -req -in server.csr -CA ca.pem -CAkey ca.key -CAcreateserial -out server.pem -days 2 -extfile san.ext
key client.key
openssl req -new -key client.key -out client.csr -subj /CN=client1
openssl x509 -req -in client.csr -CA ca.pem -CAkey ca.key -CAcreateserial -out client.pem -days 2
"""
    subprocess.run(["bash", "-c", script], cwd=folder, check=True, capture_output=True)


class Security(unittest.TestCase):
    """TLS with bearer tokens on one deformd, mutual TLS on another."""

    TOKEN = "py-test-token-0123456789"

    @classmethod
    def setUpClass(cls):
        cls.certs = tempfile.mkdtemp(prefix="deform-py-certs-")
        make_certificates(cls.certs)
        tokens = os.path.join(cls.certs, "tokens")
        with open(tokens, "w") as f:
            f.write(f"# token identity\n{cls.TOKEN} alice\n")
        pem = lambda name: os.path.join(cls.certs, name)  # noqa: E731
        cls.tls = Deformd("--tls-cert", pem("server.pem"), "--tls-key", pem("server.key"),
                          "--tokens", tokens).start()
        cls.mtls = Deformd("--tls-cert", pem("server.pem"), "--tls-key", pem("server.key"),
                           "--tls-client-ca", pem("ca.pem")).start()
        cls.mesh = bar_mesh(cls.certs)
        cls.groups = BAR_GROUPS

    @classmethod
    def tearDownClass(cls):
        cls.tls.stop()
        cls.mtls.stop()
        shutil.rmtree(cls.certs, ignore_errors=True)

    def pem(self, name):
        return os.path.join(self.certs, name)

    def tls_client(self, server, **kw):
        kw.setdefault("tls_ca", self.pem("ca.pem"))
        kw.setdefault("tls_server_name", "deformd.test")
        return Client(server.address, timeout=10, **kw)

    def test_tls_and_a_token_reach_every_call(self):
        with self.tls_client(self.tls, token=self.TOKEN) as c:
            self.assertEqual(c.health(), "serving")
            r = c.create_session(self.mesh, method="laplacian", groups=self.groups)
            with c.edit(r.session_id) as e:  # the stream carries the token too
                frame = e.update({"right": translation(0.0, 0.1, 0.0)})
            self.assertTrue(frame.checksum_ok)
            c.close_session(r.session_id)

    def test_a_missing_or_unknown_token_is_unauthenticated(self):
        for token in ("", "not-the-token-0123456789"):
            with self.tls_client(self.tls, token=token) as c:
                self.assertEqual(c.health(), "serving")  # health checks stay open
                with self.assertRaises(DeformError) as ctx:
                    c.info()
                self.assertEqual(ctx.exception.code, "UNAUTHENTICATED")
                with self.assertRaises(DeformError) as ctx:
                    c.edit("any")
                self.assertEqual(ctx.exception.code, "UNAUTHENTICATED")

    def test_the_token_comes_from_the_environment_by_default(self):
        saved = os.environ.get("DEFORM_TOKEN")
        os.environ["DEFORM_TOKEN"] = self.TOKEN
        try:
            with self.tls_client(self.tls) as c:
                self.assertEqual(c.info().draco_version, deformclient.frames._codec.draco_version())
        finally:
            if saved is None:
                del os.environ["DEFORM_TOKEN"]
            else:
                os.environ["DEFORM_TOKEN"] = saved

    def test_tls_needs_a_trusting_client_of_the_right_name(self):
        # retry_for=0: the refusal itself, not retries of it.
        with Client(self.tls.address, timeout=5, token=self.TOKEN, retry_for=0) as plain:
            with self.assertRaises(DeformError) as ctx:
                plain.info()
            self.assertEqual(ctx.exception.code, "UNAVAILABLE")
        with self.tls_client(self.tls, token=self.TOKEN, tls_server_name=None, retry_for=0) as wrong_name:
            with self.assertRaises(DeformError) as ctx:
                wrong_name.info()  # the certificate names deformd.test, not 127.0.0.1
            self.assertEqual(ctx.exception.code, "UNAVAILABLE")

    def test_the_example_takes_tls_and_a_token(self):
        if not os.path.exists(KNIGHT):
            self.skipTest(f"{KNIGHT} is absent")
        command = [sys.executable, os.path.join(EXAMPLES, "deform_once.py"), KNIGHT, "--method", "laplacian",
                   "--server", self.tls.address, "--tls-ca", self.pem("ca.pem"),
                   "--tls-server-name", "deformd.test"]
        env = {k: v for k, v in os.environ.items() if k != "DEFORM_TOKEN"}
        run = subprocess.run(command + ["--token", self.TOKEN], capture_output=True, text=True,
                             timeout=60, env=env)
        self.assertEqual(run.returncode, 0, run.stderr)
        self.assertIn("502 vertices deformed", run.stdout)
        run = subprocess.run(command, capture_output=True, text=True, timeout=60, env=env)
        self.assertEqual(run.returncode, 1)
        self.assertIn("UNAUTHENTICATED", run.stderr)

    def test_mutual_tls_needs_a_client_certificate(self):
        with self.tls_client(self.mtls, retry_for=0) as anonymous:
            with self.assertRaises(DeformError) as ctx:
                anonymous.info()
            self.assertEqual(ctx.exception.code, "UNAVAILABLE")
        with self.tls_client(self.mtls, tls_cert=self.pem("client.pem"), tls_key=self.pem("client.key")) as c:
            r = c.create_session(self.mesh, method="laplacian", groups=self.groups)
            self.assertIn(r.session_id, [s.session_id for s in c.sessions()])
            c.close_session(r.session_id)
        with self.assertRaises(ValueError):
            Client(self.mtls.address, tls_cert=self.pem("client.pem"))  # a certificate needs its key


if __name__ == "__main__":
    unittest.main()
