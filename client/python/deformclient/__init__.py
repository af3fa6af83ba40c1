"""Python client of deformd (deform.v1), for scripts.

Installed from client/python (see its README.md), it runs with Debian's /usr/bin/python3 and
its python3-grpcio, python3-protobuf and python3-numpy. Positions are numpy arrays; Edit
frames arrive Draco-coded (6-16 bits per vertex, as deformctl gets them) and are decoded by the
project's own decoder (the deformclient._codec extension) into the exact integer state the
server holds, checked against every frame's checksum; raw float32 frames stay an option.

    from deformclient import Client, translation
    with Client("127.0.0.1:50051") as client:
        result = client.deform("bar.obj", groups=[("base", "fixed", [0, 1, 2]),
                                                  ("top", "handle", [40, 41])],
                               targets={"top": translation(0.3, 0, 0)})
        print(result.positions.shape)   # (vertex_count, 3) float64

Responses are Records (attributes named as the proto's fields, enums by name, see
deformclient._records); a failed call raises DeformError with the gRPC status code's name.
"""

from __future__ import annotations

import os
import queue
import random
import secrets
import threading
import time
from typing import Dict, Iterable, List, Optional, Sequence, Tuple, Union

import grpc
import numpy as np

from deform.v1 import deform_pb2 as pb
from deform.v1 import deform_pb2_grpc as pb_grpc

from . import _health_pb2 as health_pb
from ._records import Record, enum_name, packed_doubles, to_record
from .frames import Frame, GridState
from .targets import Affine, affine, translation
from .scenario import Scenario, load_scenario

__all__ = ["Client", "EditSession", "DeformError", "add_connection_arguments", "Affine", "affine",
           "translation", "Frame", "GridState", "Record", "Scenario", "load_scenario", "FORMATS",
           "CODECS"]

FORMATS = {
    "obj": pb.MESH_FORMAT_OBJ,
    "off": pb.MESH_FORMAT_OFF,
    "ply": pb.MESH_FORMAT_PLY,
    "stl": pb.MESH_FORMAT_STL,
    "mesh": pb.MESH_FORMAT_MEDIT,
    "drc": pb.MESH_FORMAT_DRACO,
}
# Frame codecs by the names deformctl's --codec takes.
CODECS = {"draco": pb.CODEC_DRACO, "raw": pb.CODEC_RAW_FLOAT32}

Group = Tuple[str, str, Sequence[int]]  # (name, "fixed" | "handle", control point ids)
_END = object()  # the end of an Edit stream, in EditSession's inbox


class DeformError(Exception):
    """A failed call: `code` is the gRPC status code name ("INVALID_ARGUMENT"), `message` the
    server's message."""

    def __init__(self, code: str, message: str):
        """An error of status code name `code` with the server's `message`."""
        super().__init__(f"{code}: {message}")
        self.code = code
        self.message = message

    @classmethod
    def from_rpc(cls, error: grpc.RpcError) -> "DeformError":
        """The DeformError of a failed gRPC call."""
        return cls(error.code().name, error.details() or "")


Target = Union[Affine, np.ndarray, Sequence[float], Sequence[Sequence[float]]]


def _retryable(error: grpc.RpcError) -> bool:
    """UNAVAILABLE, except a failed TLS handshake, which fails the same way every time."""
    if error.code() != grpc.StatusCode.UNAVAILABLE:
        return False
    message = (error.details() or "").lower()
    return not any(w in message for w in ("handshake", "ssl", "certificate"))


def _groups(groups: Iterable[Group]) -> List["pb.VertexGroup"]:
    out = []
    for name, role, vertices in groups:
        if role not in ("fixed", "handle"):
            raise ValueError(f"group {name!r}: role must be 'fixed' or 'handle'")
        ids = np.asarray(vertices, dtype=np.int64).ravel()
        if ids.size and ids.min() < 0:
            raise ValueError(f"group {name!r}: ids are 0-based, got {ids.min()}")
        out.append(pb.VertexGroup(
            name=name,
            role=pb.VertexGroup.ROLE_FIXED if role == "fixed" else pb.VertexGroup.ROLE_HANDLE,
            vertices=ids.tolist()))
    return out


def _targets(targets: Dict[str, Target]) -> List["pb.GroupTarget"]:
    """Affine values are matrices; anything else is explicit positions (x y z per vertex of the
    group, flat or one row per vertex)."""
    out = []
    for name, value in targets.items():
        if isinstance(value, Affine):
            out.append(pb.GroupTarget(group=name, affine=pb.Affine(m=value.m)))
        else:
            xyz = np.asarray(value, dtype=np.float64).ravel()
            out.append(pb.GroupTarget(group=name, positions=pb.Positions(xyz=xyz.tolist())))
    return out


def _read_mesh(path: str) -> Tuple[int, bytes]:
    ext = os.path.splitext(path)[1].lstrip(".").lower()
    if ext not in FORMATS:
        raise ValueError(f"cannot tell the mesh format of {path!r} (use .{', .'.join(FORMATS)})")
    with open(path, "rb") as f:
        return FORMATS[ext], f.read()


def _read_pem(path: Optional[str]) -> Optional[bytes]:
    if not path:
        return None
    with open(path, "rb") as f:
        return f.read()


def add_connection_arguments(parser):
    """Adds deformctl's connection options to an argparse parser: --server, --timeout, --token
    (default $DEFORM_TOKEN), --tls-ca, --tls-cert, --tls-key, --tls-server-name; Client.from_arguments
    connects with what was parsed."""
    parser.add_argument("--server", default="127.0.0.1:50051", help="server address HOST:PORT")
    parser.add_argument("--timeout", type=float, default=30.0, help="deadline of unary calls, seconds")
    parser.add_argument("--token", help="bearer token (default: $DEFORM_TOKEN)")
    parser.add_argument("--tls-ca", help="PEM CA of the server's certificate: connect with TLS")
    parser.add_argument("--tls-cert", help="PEM client certificate (mutual TLS)")
    parser.add_argument("--tls-key", help="PEM key of --tls-cert")
    parser.add_argument("--tls-server-name", help="name to check in the server's certificate")


class Client:
    """A connection to deformd. Every call raises DeformError when it fails."""

    @classmethod
    def from_arguments(cls, args) -> "Client":
        """A Client from the options add_connection_arguments added (an argparse Namespace)."""
        return cls(args.server, timeout=args.timeout, token=args.token, tls_ca=args.tls_ca,
                   tls_cert=args.tls_cert, tls_key=args.tls_key,
                   tls_server_name=args.tls_server_name)

    def __init__(self, address: str = "127.0.0.1:50051", *, timeout: float = 30.0,
                 token: Optional[str] = None, tls_ca: Optional[str] = None,
                 tls_cert: Optional[str] = None, tls_key: Optional[str] = None,
                 tls_server_name: Optional[str] = None, max_receive_bytes: int = 256 << 20,
                 retry_for: float = 20.0):
        """Connects as deformctl does (client/client.h, ConnectOptions).

        timeout: deadline of unary calls, seconds. token: sent as 'authorization: Bearer TOKEN'
        on every call (default: $DEFORM_TOKEN). tls_ca: PEM file of the CA that signed the
        server's certificate: connect with TLS (tls_cert alone: TLS with the system's roots).
        tls_cert, tls_key: PEM client certificate and key (mutual TLS). tls_server_name: the
        name to check in the server's certificate instead of the address's host.
        max_receive_bytes: the largest message accepted (keyframes of huge meshes are large).
        retry_for: seconds a call keeps retrying UNAVAILABLE (a replica restarting, a session
        moving to another replica behind a balancer), with backoff from 50 ms to 0.25 s; 0 never
        retries. Calls about a session carry its id as `x-deform-session` metadata, which a
        balancer routes on. (Edit streams do not reconnect by themselves here; the C++ client
        library's do.)
        """
        self.timeout = timeout
        self.retry_for = retry_for
        if token is None:
            token = os.environ.get("DEFORM_TOKEN", "")
        # Metadata rather than call credentials: gRPC drops those on insecure channels.
        self._metadata = (("authorization", f"Bearer {token}"),) if token else ()
        # The channel's own reconnection backoff would outlast a quick restart: retry the
        # connection as often as the calls do.
        options = [("grpc.max_receive_message_length", max_receive_bytes),
                   ("grpc.keepalive_time_ms", 60_000),
                   ("grpc.initial_reconnect_backoff_ms", 100),
                   ("grpc.min_reconnect_backoff_ms", 100),
                   ("grpc.max_reconnect_backoff_ms", 1000)]
        if tls_ca or tls_cert:
            if bool(tls_cert) != bool(tls_key):
                raise ValueError("tls_cert and tls_key go together")
            credentials = grpc.ssl_channel_credentials(root_certificates=_read_pem(tls_ca),
                                                       private_key=_read_pem(tls_key),
                                                       certificate_chain=_read_pem(tls_cert))
            if tls_server_name:
                options.append(("grpc.ssl_target_name_override", tls_server_name))
            self.channel = grpc.secure_channel(address, credentials, options=options)
        else:
            self.channel = grpc.insecure_channel(address, options=options)
        self.stub = pb_grpc.DeformationStub(self.channel)
        # Deform's answer as bytes, so that its positions become one np.frombuffer.
        self._deform_raw = self.channel.unary_unary(
            "/deform.v1.Deformation/Deform", request_serializer=pb.DeformRequest.SerializeToString,
            response_deserializer=None)
        self._health_check = self.channel.unary_unary(
            "/grpc.health.v1.Health/Check",
            request_serializer=health_pb.HealthCheckRequest.SerializeToString,
            response_deserializer=health_pb.HealthCheckResponse.FromString)

    def close(self):
        """Closes the channel."""
        self.channel.close()

    def __enter__(self) -> "Client":
        return self

    def __exit__(self, *exc):
        self.close()

    def _call(self, method, request, session_id: str = "", retry: bool = True):
        """One call; `request` is a message, or a function making the request iterator of a
        client-streaming call anew for each attempt."""
        metadata = self._metadata + ((("x-deform-session", session_id),) if session_id else ())
        deadline = time.monotonic() + (self.retry_for if retry else 0)
        delay = 0.05
        while True:
            try:
                return method(request() if callable(request) else request, timeout=self.timeout,
                              metadata=metadata)
            except grpc.RpcError as e:
                pause = delay * random.uniform(0.8, 1.2)
                if not _retryable(e) or time.monotonic() + pause > deadline:
                    raise DeformError.from_rpc(e) from None
            time.sleep(pause)
            delay = min(2 * delay, 0.25)
            try:  # give a reconnecting channel a moment
                grpc.channel_ready_future(self.channel).result(timeout=1)
            except grpc.FutureTimeoutError:
                pass

    def health(self, service: str = "") -> str:
        """The grpc.health.v1 status of `service` ("" = the whole server): "serving",
        "not_serving" (e.g. while snapshots are restored), "service_unknown" or "unknown"."""
        r = self._call(self._health_check, health_pb.HealthCheckRequest(service=service), retry=False)
        return enum_name(health_pb.HealthCheckResponse.ServingStatus.DESCRIPTOR, r.status)

    def info(self) -> Record:
        """The server's version, state and limits (ServerInfo: version, draco_version,
        listen_address, metrics_url, tls, mutual_tls, auth_required, data_dir, uptime_s,
        max_message_bytes, max_sessions, max_memory_bytes, solver_threads,
        snapshot_failures, ...)."""
        return to_record(self._call(self.stub.GetServerInfo, pb.GetServerInfoRequest()))

    def methods(self) -> List[Record]:
        """The methods the server offers (Method: name, description, iterative, options,
        controls, inputs, drives)."""
        return to_record(self._call(self.stub.ListMethods, pb.ListMethodsRequest())).methods

    def create_session(self, path: str, method: str = "arap", options: Optional[Dict[str, str]] = None,
                       groups: Iterable[Group] = (), label: str = "", quantization: float = 0.0,
                       strict: bool = False, chunk_bytes: int = 1 << 20) -> Record:
        """Uploads a mesh file in chunks and creates a session (with groups, if given).
        quantization: frame grid step as a fraction of the bounding-box diagonal (0 = the
        server's default). Returns the CreateSessionResponse (session_id, vertex_count,
        grid, validation, timings, ...)."""
        fmt, data = _read_mesh(path)
        header = pb.CreateSessionHeader(format=fmt, total_bytes=len(data), method=method,
                                        options=options or {}, label=label or path,
                                        quantization=quantization, strict=strict,
                                        groups=_groups(groups),
                                        # Proposed here, so that a balancer routes this call
                                        # where the session's later calls go.
                                        session_id=secrets.token_hex(8))

        def requests():
            yield pb.CreateSessionRequest(header=header)
            for off in range(0, len(data), chunk_bytes):
                yield pb.CreateSessionRequest(data=data[off:off + chunk_bytes])

        return to_record(self._call(self.stub.CreateSession, requests, session_id=header.session_id))

    def set_groups(self, session_id: str, groups: Iterable[Group]) -> Record:
        """Replaces the session's groups and factorizes (SetGroupsResponse)."""
        request = pb.SetGroupsRequest(session_id=session_id, groups=_groups(groups))
        return to_record(self._call(self.stub.SetGroups, request, session_id=session_id))

    def session(self, session_id: str) -> Record:
        """One session (SessionInfo; state "ready", "factorized" or "editing")."""
        return to_record(self._call(self.stub.GetSession, pb.GetSessionRequest(session_id=session_id),
                                    session_id=session_id))

    def sessions(self) -> List[Record]:
        """The caller's sessions (SessionInfo each)."""
        return to_record(self._call(self.stub.ListSessions, pb.ListSessionsRequest())).sessions

    def close_session(self, session_id: str):
        """Closes a session."""
        self._call(self.stub.CloseSession, pb.CloseSessionRequest(session_id=session_id),
                   session_id=session_id)

    def deform(self, path: str, groups: Iterable[Group], targets: Dict[str, Target],
               method: str = "arap", options: Optional[Dict[str, str]] = None,
               iterations: int = 0, output_format: Optional[str] = None,
               parameter: Optional[float] = None) -> Record:
        """One shot: uploads the mesh file with groups and targets and returns a Record with
        `positions` (float64, one row per vertex, in the file's vertex order), `stats`,
        `timings` and `mesh`: the deformed mesh as a file (faces included) when
        output_format ("obj", "ply" or "drc") is given, else b"". parameter: the drive of
        methods driven by one (ListMethods: drives)."""
        fmt, data = _read_mesh(path)
        request = pb.DeformRequest(format=fmt, mesh=data, method=method, options=options or {},
                                   groups=_groups(groups), targets=_targets(targets),
                                   iterations=iterations)
        if output_format:
            if output_format not in FORMATS:
                raise ValueError(f"unknown output format {output_format!r}")
            request.output_format = FORMATS[output_format]
        if parameter is not None:
            request.parameter = parameter
        raw = self._call(self._deform_raw, request)
        response = pb.DeformResponse.FromString(raw)
        positions = packed_doubles(raw, pb.DeformResponse.POSITIONS_FIELD_NUMBER)
        if positions is None:  # not packed (another encoder): the parsed field
            positions = np.array(response.positions, dtype=np.float64)
        result = to_record(pb.DeformResponse(stats=response.stats, timings=response.timings,
                                             mesh=response.mesh))
        result.positions = positions.reshape(-1, 3).copy()  # writable, owned by the caller
        return result

    def edit(self, session_id: str, *, codec: str = "draco", iterations: int = 0,
             resume: Optional[Tuple[int, np.ndarray]] = None, time_scale: float = 0.0,
             paused: bool = False) -> "EditSession":
        """Opens an Edit stream on a session with groups and waits for the server's `attached`
        answer. codec: "draco" (decoded here into the exact grid state) or "raw" (float32 per
        coordinate). iterations: per frame for iterative methods (0 = the method's option).
        resume: (frame_id, state) of an earlier stream (EditSession.resume_point()) to
        continue with deltas when the server still holds it. Simulated sessions (methods driven
        by "time", e.g. shape_matching) step by themselves once attached: time_scale is simulated
        seconds per wall second (0 = real time), paused attaches with the clock stopped (see
        EditSession.step)."""
        return EditSession(self, session_id, codec=codec, iterations=iterations, resume=resume,
                           time_scale=time_scale, paused=paused)


class EditSession:
    """An Edit stream. update() sends targets and returns the first frame that includes them;
    read() returns the next frame (refinements too). Every frame is applied to `grid` (the
    exact integer state) and acknowledged, which returns flow-control credit to the server.
    As a context manager it ends the stream on exit; an error raised inside the block is
    raised once, and the stream is cancelled."""

    def __init__(self, client: Client, session_id: str, *, codec: str = "draco",
                 iterations: int = 0, resume: Optional[Tuple[int, np.ndarray]] = None,
                 time_scale: float = 0.0, paused: bool = False):
        """Opens the stream (see Client.edit)."""
        if codec not in CODECS:
            raise ValueError(f"codec must be one of {', '.join(CODECS)}")
        self._outbox: "queue.Queue" = queue.Queue()
        self._sequence = 0
        self._closed = False   # writes done (no more updates or acks)
        self._failed = False   # an error was raised already: close() does not raise it again
        attach = pb.Attach(session_id=session_id, codec=CODECS[codec], iterations=iterations,
                           accept_parts=True,  # GridState decodes payload_parts
                           time_scale=time_scale, paused=paused)
        if resume is not None and resume[0] > 0:
            attach.resume_frame_id = resume[0]
            attach.resume_checksum = GridState.checksum_of(resume[1])
        self._outbox.put(pb.EditRequest(attach=attach))
        # Streams carry no deadline: they live as long as the user edits.
        self._responses = client.stub.Edit(iter(self._outbox.get, None),
                                           metadata=client._metadata +
                                           (("x-deform-session", session_id),))
        self._inbox: "queue.Queue" = queue.Queue()
        self._ended = False  # the end of the stream (or its error) was taken from the inbox
        threading.Thread(target=self._pump, name="deformclient-edit", daemon=True).start()
        try:
            first = self._next(timeout=client.timeout)  # the attach answer, as a unary call's
        except TimeoutError:
            self.cancel()
            raise DeformError("DEADLINE_EXCEEDED", "the server did not answer attach in time") from None
        if first is None or first.WhichOneof("kind") != "attached":
            self.cancel()
            raise DeformError("INTERNAL", "the server did not answer attach with 'attached'")
        self.attached = to_record(first.attached)
        grid = first.attached.grid
        self.grid = GridState(first.attached.vertex_count,
                              (grid.origin.x, grid.origin.y, grid.origin.z), grid.step)
        if resume is not None and first.attached.resumed:
            self.grid.resume(resume[0], resume[1])
        self.last_frame: Optional[Frame] = None
        self.checksum_failures = 0  # frames that could not be applied or did not match

    def _pump(self):
        """Moves the stream's responses into the inbox, on its own thread, so that reads can
        wait with a timeout; the end of the stream (_END) or its error comes last."""
        try:
            for response in self._responses:
                self._inbox.put(response)
            self._inbox.put(_END)
        except grpc.RpcError as e:
            self._inbox.put(e)

    def _next(self, timeout: Optional[float] = None):
        """The next response, None at the end of the stream. Raises TimeoutError when none came
        within `timeout` seconds, DeformError (once) when the stream failed."""
        if self._ended:
            return None
        try:
            item = self._inbox.get(timeout=timeout)
        except queue.Empty:
            raise TimeoutError(f"no answer from the Edit stream within {timeout} s") from None
        if item is _END:
            self._ended = True
            return None
        if isinstance(item, grpc.RpcError):
            self._ended = True
            self._failed = True
            self._closed = True
            self._outbox.put(None)
            raise DeformError.from_rpc(item) from None
        return item

    def send(self, targets: Optional[Dict[str, Target]] = None, *, parameter: Optional[float] = None,
             pose=None, client_time_ns: int = 0) -> int:
        """Sends an update without waiting for its frame and returns its sequence number.
        targets: by group name, Affine or explicit positions (groups not listed keep theirs);
        parameter / pose: the drive of methods driven by one (ListMethods: drives)."""
        if self._closed:
            raise DeformError("FAILED_PRECONDITION", "the Edit stream is closed")
        self._sequence += 1
        update = pb.HandleUpdate(sequence=self._sequence, targets=_targets(targets or {}),
                                 client_time_ns=client_time_ns)
        if parameter is not None:
            update.parameter = parameter
        elif pose is not None:
            update.pose.xyz.extend(np.asarray(pose, dtype=np.float64).ravel().tolist())
        self._outbox.put(pb.EditRequest(update=update))
        return self._sequence

    def update(self, targets: Optional[Dict[str, Target]] = None, *, timeout: Optional[float] = None,
               **drive) -> Frame:
        """Sends an update (as send(), which takes the drive keywords) and returns the first
        frame that includes it with a matching checksum (frames in between are applied and
        acknowledged too). When that frame does not match, a keyframe is requested; raises
        DeformError DATA_LOSS when keyframes do not match either, TimeoutError when no such
        frame came within `timeout` seconds (None: wait)."""
        sequence = self.send(targets, **drive)
        deadline = None if timeout is None else time.monotonic() + timeout
        failed = 0
        while True:
            frame = self.read(None if deadline is None else max(0.0, deadline - time.monotonic()))
            if frame is None:
                self._failed = True
                raise DeformError("UNAVAILABLE", "the Edit stream ended before the update's frame")
            if frame.sequence < sequence:
                continue
            if frame.checksum_ok:
                return frame
            # The Ack told the server, which then codes a keyframe, but only solves again on
            # request: without one, a linear method would send nothing more.
            failed += 1
            if failed > 2:
                self.cancel()
                raise DeformError("DATA_LOSS", f"frame {frame.frame_id}: the decoded state does "
                                  "not match the server's checksum, keyframes neither")
            self.request_keyframe()

    def read(self, timeout: Optional[float] = None) -> Optional[Frame]:
        """Blocks for the next frame, applies and acknowledges it; None at the end of the
        stream, TimeoutError when no frame came within `timeout` seconds (None: wait; an
        iterative method's refinement frames stop once it converged). A frame whose checksum
        does not match is acknowledged with another checksum, so the server sends a keyframe
        next (Frame.checksum_ok tells)."""
        while True:
            response = self._next(timeout)
            if response is None:
                return None
            if response.WhichOneof("kind") == "frame":
                break
        message = response.frame
        ok = self.grid.apply(message)
        if not ok:
            self.checksum_failures += 1
        if not self._closed:
            checksum = message.checksum if ok else message.checksum ^ 0xFFFFFFFFFFFFFFFF
            self._outbox.put(pb.EditRequest(ack=pb.Ack(frame_id=message.frame_id, checksum=checksum)))
        self.last_frame = self.grid.frame(message, ok)
        return self.last_frame

    def request_keyframe(self):
        """Asks the server for a keyframe."""
        if not self._closed:
            self._outbox.put(pb.EditRequest(request_keyframe=True))

    def _simulation(self, action: int):
        if not self._closed:
            self._outbox.put(pb.EditRequest(simulation=pb.SimulationControl(action=action)))

    def pause(self):
        """Simulated sessions: stops the clock (no frames until resume() or step())."""
        self._simulation(pb.SimulationControl.ACTION_PAUSE)

    def resume(self):
        """Simulated sessions: runs the clock again, from now."""
        self._simulation(pb.SimulationControl.ACTION_RESUME)

    def step(self):
        """Simulated sessions: advances exactly one frame of simulated time (pausing first);
        its frame follows (read())."""
        self._simulation(pb.SimulationControl.ACTION_STEP)

    def reset(self):
        """Simulated sessions: every point, velocity and handle target back at rest, time 0."""
        self._simulation(pb.SimulationControl.ACTION_RESET)

    @property
    def state(self) -> np.ndarray:
        """The integer state after the newest applied frame (int32, one row per vertex)."""
        return self.grid.state

    @property
    def positions(self) -> np.ndarray:
        """The newest state as positions: origin + step * q (float64, one row per vertex)."""
        return self.grid.origin + self.grid.step * self.grid.state

    def resume_point(self) -> Tuple[int, np.ndarray]:
        """(frame id, state) of the newest applied frame, for Client.edit(resume=...)."""
        return self.grid.last_frame_id, self.grid.state

    def close(self):
        """Ends the stream: no more updates; frames still coming are applied, then the
        server's final status is checked (raises DeformError unless it is OK or an error was
        raised already)."""
        if not self._closed:
            self._closed = True
            self._outbox.put(None)
        if self._failed:
            return
        while True:
            response = self._next()  # raises the stream's error, if any
            if response is None:
                return
            if response.WhichOneof("kind") == "frame":
                self.grid.apply(response.frame)

    def cancel(self):
        """Cancels the stream at once (no status is checked)."""
        self._closed = True
        self._failed = True
        self._outbox.put(None)
        self._responses.cancel()

    def __enter__(self) -> "EditSession":
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc_type is not None:
            self.cancel()  # the block's own error is the one raised
        else:
            self.close()
