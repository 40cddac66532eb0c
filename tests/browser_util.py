"""Helpers of the visualization tests: a fabricated run, headless chromium.

``fabricate_run`` writes a plausible ``run.npz``/``run.json`` (the robot in
its reference posture, base swaying and moving forward, ZMP alternating
between the feet, m g / P on each sole corner) so that the views can be
tested without the walking loop.
"""

from __future__ import annotations

import importlib
import json
import os
import shutil
from pathlib import Path

import numpy as np
import pinocchio as pin

CHROMIUM_FLAGS = [
    "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader",
    "--disable-dev-shm-usage", "--disable-background-networking",
    "--disable-component-update", "--disable-sync", "--no-first-run",
]


def chromium_path() -> str | None:
    """The system chromium, or None (never a downloaded browser)."""
    if Path("/usr/bin/chromium").is_file():
        return "/usr/bin/chromium"
    return shutil.which("chromium")


def browser_skip_reason() -> str | None:
    """Why browser tests cannot run here, or None when they can.

    In CI (``CI`` set) they never skip: a missing browser fails them.
    """
    if os.environ.get("CI"):
        return None
    if chromium_path() is None:
        return "no system chromium (/usr/bin/chromium or chromium in PATH)"
    try:
        importlib.import_module("playwright.sync_api")
    except ImportError:
        return "Python playwright is not installed"
    return None


def fabricate_run(run_dir, robot, *, duration=2.0, dt=0.001, n_steps=2,
                  step_length=0.15, seed=42) -> Path:
    """Write a fake run of ``duration`` seconds into ``run_dir``."""
    rng = np.random.default_rng(seed)
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    q0, _ = robot.reference_state()
    model, data = robot.model, robot.model.createData()
    t = np.arange(0.0, duration + dt / 2, dt)
    n = len(t)
    pin.framesForwardKinematics(model, data, q0)
    soles = {s: data.oMf[i].translation.copy()
             for s, i in robot.sole_frame_ids.items()}
    advance = n_steps * step_length * np.clip(t / duration, 0.0, 1.0)
    sway = 0.05 * np.sin(2 * np.pi * t * n_steps / (2 * duration))
    q = np.tile(q0, (n, 1))
    q[:, 0] += advance
    q[:, 1] += sway
    com = np.zeros((n, 3))
    c = None
    for i in range(n):
        if i % 20 == 0:
            c = pin.centerOfMass(model, data, q[i]).copy()
        com[i] = c
    zmp_ref = np.stack(
        [advance, np.sign(np.round(sway, 6)) * soles["left"][1]], axis=1)
    com_ref = com.copy()
    com_ref[:, 1] = q[:, 1] - q0[1] + com[0, 1]
    zmp = zmp_ref + 0.005 * rng.standard_normal((n, 2))
    zmp[int(0.95 * n):] = np.nan
    corners = robot.description.sole_corners_in_sole
    points = np.concatenate([corners + soles[s] for s in ("left", "right")])
    points = np.tile(points, (n, 1, 1))
    points[:, :, 0] += advance[:, None]
    forces = np.zeros_like(points)
    forces[:, :, 2] = robot.mass * 9.81 / points.shape[1]
    forces[:, :4, 0] = 30.0  # a tangential part on the left corners
    swing = np.full((n, 3), np.nan)
    swing[n // 4: n // 2] = soles["right"] + [step_length, 0.0, 0.0]
    nj = model.nv - 6
    tau = 0.5 * robot.tau_max * np.sin(t[:, None] + np.arange(nj))
    footprints = []
    for k in range(n_steps + 2):
        side = "left" if k % 2 == 0 else "right"
        x = soles[side][0] + step_length * max(k - 1, 0)
        footprints.append({"side": side, "x": float(x),
                           "y": float(soles[side][1]), "yaw": 0.0,
                           "t_land": float(k * duration / (n_steps + 1))})
    np.savez(run_dir / "run.npz", t=t, q=q, v=np.zeros((n, model.nv)),
             tau=tau, com=com, com_ref=com_ref, com_des=com_ref, zmp=zmp,
             zmp_ref=zmp_ref, contact_points=points, contact_forces=forces,
             swing_target=swing, qp_time=2e-4 + 5e-5 * rng.random(n),
             qp_status=np.zeros(n, dtype=int), tau_max=robot.tau_max)
    meta = {"robot": robot.name, "dt": dt, "footprints": footprints,
            "joint_names": list(model.names)[2:], "fell": False,
            "summary": {"fabricated": True}, "gains": {}, "plan": {}}
    (run_dir / "run.json").write_text(json.dumps(meta, indent=1))
    return run_dir


#: JavaScript: state of the meshcat scene for a list of node paths.
#: Returns, per path, whether the node exists, whether its object has a
#: loaded geometry, and its world position.
SCENE_STATE_JS = """
(paths) => {
  function lookup(path) {
    let node = viewer.scene_tree;
    for (const name of path.split("/").filter(s => s.length > 0)) {
      node = node.children[name];
      if (node === undefined) return null;
    }
    return node;
  }
  function loaded(node) {
    let ok = false;
    node.object.traverse(o => {
      const g = o.geometry;
      if (g && g.attributes && g.attributes.position &&
          g.attributes.position.count > 0) ok = true;
    });
    return ok;
  }
  viewer.scene.updateMatrixWorld(true);
  const out = {};
  for (const p of paths) {
    const node = lookup(p);
    if (node === null) { out[p] = {exists: false}; continue; }
    const obj = node.children["<object>"];
    const e = node.object.matrixWorld.elements;
    out[p] = {
      exists: true,
      loaded: loaded(node),
      isMesh: obj !== undefined && obj.object.isMesh === true,
      posed: node.object.position.lengthSq() > 0 ||
             Math.abs(node.object.quaternion.w) < 1 - 1e-9,
      world: [e[12], e[13], e[14]],
      visible: node.object.visible,
    };
  }
  return out;
}
"""


def wait_scene_ready(page, paths, timeout_s=40.0):
    """Wait until every path has a loaded geometry and a pose; its state."""
    import time

    deadline = time.monotonic() + timeout_s
    state = {}
    while time.monotonic() < deadline:
        state = page.evaluate(SCENE_STATE_JS, list(paths))
        if all(s.get("exists") and s.get("loaded") and s.get("posed")
               for s in state.values()):
            return state
        page.wait_for_timeout(250)
    missing = [p for p, s in state.items()
               if not (s.get("exists") and s.get("loaded") and s.get("posed"))]
    raise AssertionError(
        f"{len(missing)} of {len(state)} nodes not loaded and posed after "
        f"{timeout_s} s, e.g. {missing[:5]}")


def png_pixels(png: bytes) -> np.ndarray:
    """RGB pixels of a PNG screenshot. Shape (H, W, 3), uint8."""
    import io

    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"))


def changed_fraction(a: bytes, b: bytes, threshold: int = 24) -> float:
    """Fraction of pixels that differ by more than ``threshold``."""
    pa, pb = png_pixels(a).astype(int), png_pixels(b).astype(int)
    return float((np.abs(pa - pb).max(axis=2) > threshold).mean())


def set_visible_js(page, path, visible):
    """Show or hide a node of the page's meshcat scene and redraw."""
    page.evaluate(
        """([path, visible]) => {
          let node = viewer.scene_tree;
          for (const n of path.split("/").filter(s => s.length > 0))
            node = node.children[n];
          node.object.visible = visible;
          viewer.set_dirty();
        }""", [path, visible])


def listening_sockets(pid):
    """``(address, port)`` of the TCP sockets process ``pid`` listens on."""
    import os

    inodes = set()
    for fd in os.listdir(f"/proc/{pid}/fd"):
        try:
            link = os.readlink(f"/proc/{pid}/fd/{fd}")
        except OSError:
            continue
        if link.startswith("socket:["):
            inodes.add(link[8:-1])
    out = []
    for table, v6 in (("/proc/net/tcp", False), ("/proc/net/tcp6", True)):
        try:
            lines = Path(table).read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            f = line.split()
            if f[3] != "0A" or f[9] not in inodes:  # 0A: LISTEN
                continue
            hexaddr, hexport = f[1].split(":")
            raw = bytes.fromhex(hexaddr)
            if v6:
                words = [raw[i:i + 4][::-1] for i in range(0, 16, 4)]
                import ipaddress
                addr = str(ipaddress.IPv6Address(b"".join(words)))
            else:
                addr = ".".join(str(b) for b in raw[::-1])
            out.append((addr, int(hexport, 16)))
    return out


def process_gone(pid):
    """Whether no process ``pid`` runs any more (zombies count as gone)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return True
    return stat.rsplit(")", 1)[1].split()[0] == "Z"


def child_pids(pid=None):
    """Pids of the live (non-zombie) children of process ``pid``."""
    import os

    pid = os.getpid() if pid is None else pid
    out = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(stat[1]) == pid and stat[0] != "Z":
            out.append(int(entry.name))
    return out
