"""The guard's load measures: one encoding per broadcast window (app.guard.broadcast) and a callback pool whose
idle threads end (app.guard.elastic_executor), at the unit level and through a real server."""

from __future__ import annotations

import asyncio
import gc
import threading

import msgspec
import numpy as np
import pytest
import viser
import zstandard
from viser import _messages

from app.guard import GuardConfigError, GuardHookError, install_guard, viser_hooks
from app.guard.broadcast import SharedEncoder
from app.guard.elastic_executor import ElasticExecutor
from app.guard.loop_event import LoopBoundEvent
from tests.ws_client import WsClient, wait_until


def decode(frame: bytes) -> tuple[dict, list[bytes]]:
    """A frame as the browser reads it: the msgpack part, and each binary buffer (8-byte aligned)."""
    inner_size = int.from_bytes(frame[0:8], "little")
    compressed_size = int.from_bytes(frame[8:16], "little")
    inner = msgspec.msgpack.decode(
        zstandard.ZstdDecompressor().decompress(frame[16 : 16 + compressed_size], max_output_size=inner_size)
    )
    buffers, offset = [], 16 + compressed_size
    for length in inner["binaryBufferLengths"]:
        offset += (8 - offset % 8) % 8
        buffers.append(frame[offset : offset + length])
        offset += length
    assert offset == len(frame)
    return inner, buffers


def window() -> list:
    vertices = np.arange(12, dtype=np.float32).reshape(4, 3)
    faces = np.array([[0, 1, 2], [1, 2, 3]], dtype=np.uint32)
    return [
        _messages.SetPositionMessage("/a", (1.0, 2.0, 3.0)),
        _messages.MeshMessage("/m", mesh_props(vertices, faces)),
        _messages.SetOrientationMessage("/a", (1.0, 0.0, 0.0, 0.0)),
        _messages.MeshMessage("/n", mesh_props(vertices + 1, faces[::-1].copy())),  # no buffer equal to another
    ]


def mesh_props(vertices: np.ndarray, faces: np.ndarray) -> _messages.MeshProps:
    return _messages.MeshProps(
        vertices=vertices,
        faces=faces,
        color=(1, 2, 3),
        wireframe=False,
        opacity=None,
        flat_shading=False,
        side="front",
        material="standard",
        scale=1.0,
        cast_shadow=True,
        receive_shadow=True,
    )


# -- SharedEncoder -------------------------------------------------------------------------------------------


def test_frame_carries_what_viser_would_send():
    messages = window()
    frame, stamp = SharedEncoder().frame(messages)
    inner, buffers = decode(frame)
    expected_buffers: list[memoryview] = []
    expected = [m.as_serializable_dict(expected_buffers) for m in messages]
    assert inner["messages"] == msgspec.msgpack.decode(msgspec.msgpack.encode(expected))
    assert inner["timestampSec"] == stamp
    assert buffers == [bytes(b) for b in expected_buffers]
    # the second mesh's placeholders index its own buffers, not the first mesh's
    assert inner["messages"][3]["props"]["vertices"]["__binary_index"] == 2
    assert np.frombuffer(buffers[2], np.float32).tolist() == (np.arange(12) + 1).tolist()


def test_equal_buffers_travel_once_and_resolve_for_every_placeholder():
    vertices = np.random.default_rng(1).random((500, 3)).astype(np.float32)
    faces = (np.arange(1500, dtype=np.uint32) % 500).reshape(500, 3)
    messages = [_messages.MeshMessage(f"/ghost{i}", mesh_props(vertices, faces)) for i in range(3)]
    messages.append(_messages.MeshMessage("/other", mesh_props(vertices + 1, faces)))
    frame, _ = SharedEncoder().frame(messages)
    inner, buffers = decode(frame)
    assert len(buffers) == 3  # vertices, faces (shared by the three ghosts), the other mesh's vertices
    assert len(frame) < 2 * (vertices.nbytes + faces.nbytes) + vertices.nbytes
    for message, expected in zip(inner["messages"], [vertices] * 3 + [vertices + 1], strict=True):
        props = message["props"]
        got = np.frombuffer(buffers[props["vertices"]["__binary_index"]], np.float32).reshape(-1, 3)
        np.testing.assert_array_equal(got, expected)
        got_faces = np.frombuffer(buffers[props["faces"]["__binary_index"]], np.uint32).reshape(-1, 3)
        np.testing.assert_array_equal(got_faces, faces)


def test_same_window_is_encoded_once_and_packed_messages_are_reused():
    encoder = SharedEncoder()
    messages = window()
    first, stamp = encoder.frame(messages)
    again, again_stamp = encoder.frame(list(messages), not_before=stamp)
    assert again is first and again_stamp == stamp
    assert (encoder.encoded, encoder.shared) == (1, 1)
    # a different window (another client's cut) is encoded, with the same packed bytes for the same messages
    shorter, _ = encoder.frame(messages[:3])
    assert encoder.encoded == 2
    assert decode(shorter)[0]["messages"] == decode(first)[0]["messages"][:3]


def test_kept_frame_older_than_the_clients_last_is_encoded_again():
    encoder = SharedEncoder()
    messages = window()
    first, stamp = encoder.frame(messages)
    later, later_stamp = encoder.frame(messages, not_before=stamp + 1.0)
    assert later is not first and later_stamp > stamp and encoder.encoded == 2


def test_kept_frames_are_bounded_and_forgotten_with_their_messages():
    encoder = SharedEncoder(max_frames=3, max_bytes=10**6)
    for i in range(10):
        encoder.frame([_messages.SetPositionMessage(f"/n{i}", (float(i), 0.0, 0.0))])
    assert len(encoder._frames) == 3 and encoder.kept_bytes == sum(len(f[2]) for f in encoder._frames.values())
    encoder.clear()
    gc.collect()
    assert encoder.kept_bytes == 0 and encoder._packed == {}


def test_oversized_frames_are_not_kept():
    encoder = SharedEncoder(max_bytes=4096)
    vertices = np.random.default_rng(0).random((2000, 3)).astype(np.float32)  # 24 kB, over max_bytes / 4
    frame, _ = encoder.frame([_messages.MeshMessage("/big", mesh_props(vertices, np.zeros((1, 3), np.uint32)))])
    assert len(frame) > 24000 and encoder.kept_bytes == 0


# -- through a guarded server ----------------------------------------------------------------------------------


@pytest.fixture
def guarded():
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    guard = install_guard(server)
    yield server, guard
    server.stop()


def test_clients_receive_the_same_frames_and_an_intact_mesh(guarded):
    # Each pose is sent only once every client has the previous one, so all three wait on the same empty
    # buffer and their next windows hold exactly that message: encoded once, handed to the two others,
    # however fast the machine is.
    server, guard = guarded
    vertices = np.random.default_rng(0).random((300, 3)).astype(np.float32)
    faces = np.arange(900, dtype=np.uint32).reshape(300, 3) % 300
    server.scene.add_mesh_simple("/mesh", vertices, faces)
    moving = server.scene.add_frame("/moving")
    origin = f"http://127.0.0.1:{server.get_port()}"
    clients = [WsClient(server.get_port(), origin).handshake() for _ in range(3)]
    frames: list[list[bytes]] = [[] for _ in clients]
    stop = threading.Event()

    def read(i: int) -> None:
        while not stop.is_set():
            try:
                frames[i].append(clients[i].ws.recv(timeout=0.1))
            except TimeoutError:
                continue

    def received(i: int) -> list[dict]:
        return [m for inner, _ in map(decode, list(frames[i])) for m in inner["messages"]]

    def positions(i: int) -> set[float]:
        return {m["position"][0] for m in received(i) if m["type"] == "SetPositionMessage" and m["name"] == "/moving"}

    threads = [threading.Thread(target=read, args=(i,)) for i in range(3)]
    for t in threads:
        t.start()
    try:
        wait_until(
            lambda: all(any(m["type"] == "ReplayDoneMessage" for m in received(i)) for i in range(3)),
            what="every scene received",
        )
        shared_before = guard.encoder.shared
        for k in range(1, 11):
            moving.position = (k * 1e-3, 0.0, 0.0)
            wait_until(lambda k=k: all(k * 1e-3 in positions(i) for i in range(3)), what=f"pose {k} everywhere")
    finally:
        stop.set()
        for t in threads:
            t.join(30)
    assert guard.encoder.shared - shared_before >= 2 * 10  # each pose encoded once for three clients
    for client_frames in frames:
        meshes = [
            (m, buffers)
            for inner, buffers in map(decode, client_frames)
            for m in inner["messages"]
            if m["type"] == "MeshMessage"
        ]
        assert len(meshes) == 1
        message, buffers = meshes[0]
        got = np.frombuffer(buffers[message["props"]["vertices"]["__binary_index"]], np.float32).reshape(-1, 3)
        np.testing.assert_array_equal(got, vertices)
    for c in clients:
        c.close()


def test_initial_scene_is_one_frame_with_each_mesh_sent_once(guarded):
    # 183 scene messages: more than viser's window of 128, so this needs the guard's enlarged window.
    server, _ = guarded
    assert viser_hooks.broadcast_buffer(server).max_window_size == viser_hooks.BROADCAST_WINDOW_MESSAGES
    vertices = np.random.default_rng(2).random((3000, 3)).astype(np.float32)
    faces = (np.arange(9000, dtype=np.uint32) % 3000).reshape(3000, 3)
    for ghost in range(3):  # like the ghost arms: the same meshes under several roots, between other nodes
        for k in range(60):
            server.scene.add_frame(f"/ghost{ghost}/g{k}", show_axes=False)
        server.scene.add_mesh_simple(f"/ghost{ghost}/g0/mesh", vertices, faces, color=(ghost, 0, 0))
    client = WsClient(server.get_port(), f"http://127.0.0.1:{server.get_port()}").handshake()
    frame = client.ws.recv(timeout=30)
    inner, buffers = decode(frame)
    meshes = [m for m in inner["messages"] if m["type"] == "MeshMessage"]
    assert len(meshes) == 3 and any(m["type"] == "ReplayDoneMessage" for m in inner["messages"])
    assert len(frame) < 1.5 * (vertices.nbytes + faces.nbytes)
    for message in meshes:
        got = np.frombuffer(buffers[message["props"]["vertices"]["__binary_index"]], np.float32).reshape(-1, 3)
        np.testing.assert_array_equal(got, vertices)
    client.close()


def test_callback_threads_end_after_a_burst_of_clients(guarded):
    server, guard = guarded
    guard.executor.idle_timeout = 0.05
    origin = f"http://127.0.0.1:{server.get_port()}"
    clients = [WsClient(server.get_port(), origin).handshake() for _ in range(20)]
    wait_until(lambda: len(server.get_clients()) == 20, what="20 clients registered")
    for c in clients:
        c.close()
    wait_until(lambda: len(server.get_clients()) == 0, what="clients gone")
    wait_until(lambda: guard.executor.thread_count == 0, what="idle callback threads ended")


def test_changed_producer_fails_loudly(guarded, monkeypatch):
    server, _ = guarded

    async def another_producer(websocket, buffer, client_id, backlog_done_message=None):
        pass

    monkeypatch.setattr(viser_hooks, "_ORIGINAL_PRODUCER", another_producer)
    with pytest.raises(GuardHookError, match=r"_message_producer as in viser 1\.1\.1"):
        viser_hooks.check_hook_points(server)


def test_unguarded_server_keeps_visers_own_encoding():
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        assert getattr(server._websock_server._broadcast_buffer, viser_hooks._ENCODER_ATTRIBUTE, None) is None
        server.gui.add_number("n", 1)
        client = WsClient(server.get_port()).handshake()
        client.wait_for(lambda m: m["type"] == "GuiNumberMessage")
        client.close()
    finally:
        server.stop()


# -- ElasticExecutor -----------------------------------------------------------------------------------------


def test_executor_runs_tasks_and_delivers_results_and_errors():
    executor = ElasticExecutor(max_workers=2, idle_timeout=0.05)
    assert [executor.submit(pow, 2, k).result(timeout=30) for k in range(5)] == [1, 2, 4, 8, 16]
    with pytest.raises(ZeroDivisionError):
        executor.submit(lambda: 1 / 0).result(timeout=30)
    executor.shutdown()
    with pytest.raises(RuntimeError, match="after shutdown"):
        executor.submit(print)


def test_executor_caps_threads_and_ends_idle_ones():
    executor = ElasticExecutor(max_workers=3, idle_timeout=0.05)
    release = threading.Event()
    futures = [executor.submit(release.wait, 10) for _ in range(8)]
    wait_until(lambda: executor.thread_count == 3, what="three threads")
    release.set()
    assert all(f.result(timeout=30) for f in futures)
    assert executor.thread_count <= 3
    wait_until(lambda: executor.thread_count == 0, what="idle threads ended")
    assert executor.submit(lambda: "again").result(timeout=30) == "again"  # a new thread starts on demand
    executor.shutdown()
    assert executor.thread_count == 0


def test_executor_shutdown_can_cancel_queued_tasks():
    executor = ElasticExecutor(max_workers=1, idle_timeout=1.0)
    release, started = threading.Event(), threading.Event()

    def hold() -> bool:
        started.set()
        return release.wait(30)

    running = executor.submit(hold)
    started.wait(30)  # the worker has taken the first task: shutdown can only cancel the queued one
    queued = executor.submit(print, "never")
    executor.shutdown(wait=False, cancel_futures=True)
    release.set()
    assert running.result(timeout=30) and queued.cancelled()


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"max_workers": 0}, r"invalid max_workers=0: expected an integer >= 1"),
        ({"max_workers": 2.5}, r"invalid max_workers=2\.5"),
        ({"idle_timeout": 0.0}, r"invalid idle_timeout=0\.0: expected a finite number of seconds > 0"),
        ({"idle_timeout": float("nan")}, r"invalid idle_timeout=nan"),
        ({"idle_timeout": float("inf")}, r"invalid idle_timeout=inf"),
    ],
)
def test_executor_rejects_bad_settings(kwargs, match):
    with pytest.raises(GuardConfigError, match=match):
        ElasticExecutor(**kwargs)


def test_guard_runs_visers_callbacks_on_its_executor(guarded):
    server, guard = guarded
    names: list[str] = []
    server.on_client_connect(lambda client: names.append(threading.current_thread().name))
    client = WsClient(server.get_port(), f"http://127.0.0.1:{server.get_port()}").handshake()
    wait_until(lambda: names, what="connect callback ran")
    assert names[0].startswith("viser-callback-")
    assert server.gui._thread_executor is guard.executor and server.scene._thread_executor is guard.executor
    client.close()


def test_a_buffer_event_set_from_another_thread_is_set_on_its_loop_once_per_burst():
    # viser's push() sets its buffer's event from the render thread; asyncio.Event.set walks the waiters that
    # the loop thread changes ("deque mutated during iteration"). The guard's event always sets on the loop, and
    # a burst of sets (a frame's dozens of messages) schedules one wake-up, not one each.
    loop = asyncio.new_event_loop()
    runner = threading.Thread(target=loop.run_forever, daemon=True)
    runner.start()
    try:
        event = LoopBoundEvent(loop)
        setters: list[int] = []
        set_here = event._set_here
        event._set_here = lambda: (setters.append(threading.get_ident()), set_here())
        woke = asyncio.run_coroutine_threadsafe(event.wait(), loop)
        busy, release = threading.Event(), threading.Event()
        loop.call_soon_threadsafe(lambda: (busy.set(), release.wait(60)))  # the loop is busy during the burst
        assert busy.wait(30)
        for _ in range(200):
            event.set()
        release.set()
        assert woke.result(timeout=30) is True
        assert setters == [runner.ident]
        # Once that wake-up ran, the next set schedules its own: a waiter after a clear is woken too.
        asyncio.run_coroutine_threadsafe(asyncio.sleep(0), loop).result(timeout=30)
        loop.call_soon_threadsafe(event.clear)
        again = asyncio.run_coroutine_threadsafe(event.wait(), loop)
        event.set()
        assert again.result(timeout=30) is True
        assert setters == [runner.ident, runner.ident]
    finally:
        loop.call_soon_threadsafe(loop.stop)
        runner.join(30)
        loop.close()


def test_the_guard_gives_every_buffer_a_thread_safe_wakeup(guarded):
    server, guard = guarded
    assert isinstance(viser_hooks.broadcast_buffer(server).message_event, LoopBoundEvent)
    client = WsClient(server.get_port(), f"http://127.0.0.1:{server.get_port()}").handshake()
    wait_until(lambda: guard.client_count == 1, what="client served")
    (state,) = guard._clients.values()
    assert isinstance(state.connection.get_message_buffer().message_event, LoopBoundEvent)
    marker = server.gui.add_number("marker", 0)
    errors: list[BaseException] = []

    def render(offset: int) -> None:  # like the render thread: many pushes from outside the loop
        try:
            for i in range(500):
                marker.value = offset + i
        except BaseException as exc:  # the test reports any
            errors.append(exc)

    threads = [threading.Thread(target=render, args=(1000 * k,)) for k in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(60)
    assert errors == []
    client.pump(0.5)
    client.close()
