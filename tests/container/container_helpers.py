"""Helpers of the image tests: the tools, the base image, the build, and containers run with
``buildah run`` (podman's own ``run`` cannot start containers on these machines: crun may not
set rlimits and cgroups are in hybrid mode; ``buildah run --isolation chroot`` needs neither).

A container here is a buildah working container made from the built image (``buildah from``):
its own copy-on-write root file system, the image's user, working folder and environment, and
the host's network (``--network host``: a server in it answers on the host's loopback, so each
one gets a free port). ``buildah run`` starts a process in it, as ``docker run`` starts the main
process and ``docker exec`` another one. ``stop`` sends the image's ``STOPSIGNAL`` to the main
process, as ``docker stop`` / ``podman stop`` do.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import shutil
import signal
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[2]
BASE_SCRIPT = ROOT / "scripts" / "container-base.sh"
BASE_IMAGE = "localhost/spinweb-base:bookworm"
REPO = "localhost/spinweb-test"  # tagged :<pid> of the pytest session that built it
NAME_PREFIX = "spinweb-test-"  # buildah working containers: spinweb-test-<pytest pid>-<n>

# opt-out, for a machine that cannot run the image tests (documented in docs/deploy.md)
SKIP_ENV = "SPINWEB_SKIP_CONTAINER_TESTS"
# another base (it must be in podman's store: the build never pulls), e.g. the official image
BASE_ENV = "SPINWEB_TEST_BASE_IMAGE"

ISOLATION = ["--isolation", "chroot", "--network", "host"]


def require_tools() -> None:
    """Skip only on the explicit opt-out; fail when a tool or root is missing."""
    if os.environ.get(SKIP_ENV, "") not in ("", "0"):
        pytest.skip(f"{SKIP_ENV} is set: the container image is not built or run")
    how = f"run scripts/system-deps-container.sh (make test does), or set {SKIP_ENV}=1"
    for tool in ("podman", "buildah"):
        if shutil.which(tool) is None:
            pytest.fail(f"{tool} not found: {how}")
    if os.geteuid() != 0:
        pytest.fail(f"the image tests need root (debootstrap, podman, buildah): {how}")


def _run(cmd: list[str], timeout: float = 120, **kw: Any) -> subprocess.CompletedProcess[str]:
    try:
        return subprocess.run(
            cmd, capture_output=True, text=True, timeout=timeout, check=True, **kw
        )
    except subprocess.CalledProcessError as exc:
        pytest.fail(f"{' '.join(cmd[:3])} ... failed ({exc.returncode}): {exc.stderr[-3000:]}")


def ensure_base() -> str:
    """The base image's name: ``$SPINWEB_TEST_BASE_IMAGE`` if set, else the debootstrap one
    (made once by scripts/container-base.sh, about 40 s, then kept in podman's store)."""
    name = os.environ.get(BASE_ENV)
    if name:
        if subprocess.run(["podman", "image", "exists", name]).returncode != 0:
            pytest.fail(
                f"{BASE_ENV}={name}: no such image in podman's store (the build never pulls)"
            )
        return name
    if shutil.which("debootstrap") is None and not Path("/usr/sbin/debootstrap").exists():
        pytest.fail("debootstrap not found: run scripts/system-deps-container.sh (make test does)")
    env = dict(os.environ, PATH=os.environ.get("PATH", "") + ":/usr/sbin:/sbin")
    return _run(["bash", str(BASE_SCRIPT), BASE_IMAGE], timeout=900, env=env).stdout.strip()


@dataclass
class Image:
    id: str
    config: dict[str, Any]  # the image's Config (User, Env, Cmd, StopSignal, ...)
    healthcheck: dict[str, Any] | None
    size: int  # bytes, as podman reports it
    build_seconds: float
    base: str
    base_size: int

    @property
    def env(self) -> dict[str, str]:
        return dict(e.split("=", 1) for e in self.config.get("Env") or [])


def inspect(ref: str) -> dict[str, Any]:
    out = _run(["podman", "image", "inspect", ref]).stdout
    return dict(json.loads(out)[0])


def build(base: str, log: Path) -> Image:
    """``podman build`` of the repository's Dockerfile on ``base`` (docker format, so that the
    HEALTHCHECK is kept), never pulling. It reuses the layers of earlier test images, which are
    removed afterwards (those of sessions still running are left alone)."""
    iidfile = log.with_suffix(".iid")
    cmd = ["podman", "build", "--pull=never", "--format", "docker", *ISOLATION,
           "--build-arg", f"BASE_IMAGE={base}", "--iidfile", str(iidfile),
           "-t", f"{REPO}:{os.getpid()}", str(ROOT)]  # fmt: skip
    t0 = time.monotonic()
    with open(log, "wb") as out:
        proc = subprocess.run(cmd, stdout=out, stderr=subprocess.STDOUT, timeout=1800)
    seconds = time.monotonic() - t0
    if proc.returncode != 0:
        pytest.fail(f"podman build failed ({proc.returncode}):\n{log.read_text()[-6000:]}")
    iid = iidfile.read_text().strip().removeprefix("sha256:")
    _remove_stale_images()
    data = inspect(iid)
    return Image(
        id=iid,
        config=data.get("Config") or {},
        healthcheck=data.get("Healthcheck"),
        size=int(data["Size"]),
        build_seconds=seconds,
        base=base,
        base_size=int(inspect(base)["Size"]),
    )


# -- processes ------------------------------------------------------------------------------


def _children(pid: int) -> list[int]:
    """Children of every thread of ``pid`` (buildah's Go threads each start some)."""
    out = []
    for task in Path(f"/proc/{pid}/task").glob("*"):
        try:
            out += [int(p) for p in (task / "children").read_text().split()]
        except OSError:
            continue
    return out


def cmdline(pid: int) -> list[str]:
    try:
        raw = Path(f"/proc/{pid}/cmdline").read_bytes()
    except OSError:
        return []
    return [a.decode(errors="replace") for a in raw.split(b"\0") if a]


def uids(pid: int) -> list[int]:
    """Real, effective, saved and file-system uid of a process."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("Uid:"):
            return [int(x) for x in line.split()[1:]]
    raise AssertionError(f"no Uid line for {pid}")


def descendants(pid: int) -> list[int]:
    out, todo = [], [pid]
    while todo:
        for child in _children(todo.pop()):
            out.append(child)
            todo.append(child)
    return out


def _is_buildah(pid: int) -> bool:
    argv = cmdline(pid)
    return bool(argv) and os.path.basename(argv[0]).startswith("buildah")


_counter = 0


class Container:
    """A buildah working container of ``image`` running one main process."""

    def __init__(self, image: Image, workdir: Path, role: str) -> None:
        global _counter
        _counter += 1
        self.image = image
        self.role = role
        self.name = f"{NAME_PREFIX}{os.getpid()}-{_counter}-{role}"
        self.log = workdir / f"{self.name}.log"
        self.proc: subprocess.Popen[bytes] | None = None
        _run(["buildah", "from", "--name", self.name, image.id])

    def _argv(self, argv: list[str], env: dict[str, str] | None) -> list[str]:
        opts = [f"--env={k}={v}" for k, v in (env or {}).items()]
        return ["buildah", "run", *ISOLATION, *opts, self.name, "--", *argv]

    def start(self, argv: list[str], env: dict[str, str] | None = None) -> None:
        """The main process (``docker run IMAGE argv`` with ``-e`` for ``env``)."""
        self.proc = subprocess.Popen(
            self._argv(argv, env), stdin=subprocess.DEVNULL, stdout=open(self.log, "ab"),
            stderr=subprocess.STDOUT, start_new_session=True,
        )  # fmt: skip

    def exec(
        self, argv: list[str], env: dict[str, str] | None = None, timeout: float = 120
    ) -> subprocess.CompletedProcess[str]:
        """Another process in the running container (``docker exec``)."""
        return subprocess.run(
            self._argv(argv, env), capture_output=True, text=True, timeout=timeout,
            stdin=subprocess.DEVNULL,
        )  # fmt: skip

    def running(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    def main_pid(self) -> int:
        """The container's main process: the first process under ``buildah run`` that is not
        buildah's own (its chroot runtime and exec helper)."""
        assert self.proc is not None
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            for pid in descendants(self.proc.pid):
                if cmdline(pid) and not _is_buildah(pid):
                    return pid
            if self.proc.poll() is not None:
                break
            time.sleep(0.05)
        raise AssertionError(f"no main process in {self.name}: {self.log_tail()}")

    def processes(self) -> list[int]:
        """Every process of the container (buildah's helpers excluded)."""
        assert self.proc is not None
        return [p for p in descendants(self.proc.pid) if cmdline(p) and not _is_buildah(p)]

    def stop(self, timeout: float = 30.0) -> int | None:
        """``docker stop``: the image's STOPSIGNAL to the main process, then (after ``timeout``,
        compose's stop_grace_period) SIGKILL; returns the exit status of the main process."""
        if not self.running():
            return None if self.proc is None else self.proc.returncode
        sig = signal.Signals[self.image.config.get("StopSignal") or "SIGTERM"]
        with contextlib.suppress(ProcessLookupError, AssertionError):
            os.kill(self.main_pid(), sig)
        assert self.proc is not None
        try:
            return self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            self.kill()
            return None

    def kill(self) -> None:
        if self.proc is None or self.proc.poll() is not None:
            return
        for pid in reversed(self.processes()):
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)
        with contextlib.suppress(ProcessLookupError):
            self.proc.kill()
        self.proc.wait(30)

    def root(self) -> Path:
        """The root file system as the running main process sees it (volumes included)."""
        return Path(f"/proc/{self.main_pid()}/root")

    @contextlib.contextmanager
    def mounted(self) -> Any:
        """The container's root file system, on the host."""
        path = Path(_run(["buildah", "mount", self.name]).stdout.strip())
        try:
            yield path
        finally:
            subprocess.run(["buildah", "umount", self.name], capture_output=True)

    def log_tail(self, n: int = 4000) -> str:
        try:
            return f"--- {self.name}\n{self.log.read_text(errors='replace')[-n:]}"
        except OSError:
            return f"--- {self.name}: no log"

    def remove(self) -> None:
        self.stop(timeout=20)
        self.kill()
        subprocess.run(["buildah", "rm", self.name], capture_output=True)


class ContainerSet:
    """Containers made by one test or module, removed together."""

    def __init__(self, image: Image, workdir: Path) -> None:
        self.image = image
        self.dir = workdir
        self.made: list[Container] = []

    def new(self, role: str) -> Container:
        c = Container(self.image, self.dir, role)
        self.made.append(c)
        return c

    def logs(self) -> str:
        return "\n".join(c.log_tail() for c in self.made)

    def close(self) -> None:
        for c in self.made:
            c.remove()


def _remove_stale_images() -> None:
    """Test images of sessions that ended (their layers shared with newer images stay)."""
    out = subprocess.run(
        ["podman", "images", "--format", "{{.Repository}}:{{.Tag}}", REPO],
        capture_output=True, text=True,
    ).stdout  # fmt: skip
    for ref in out.split():
        tag = ref.rsplit(":", 1)[1]
        if not tag.isdigit() or not Path(f"/proc/{tag}").exists():
            subprocess.run(["podman", "rmi", ref], capture_output=True)


def remove_stale_containers() -> None:
    """Working containers left by test sessions that died (their pid is gone)."""
    out = subprocess.run(
        ["buildah", "containers", "--format", "{{.ContainerName}}"], capture_output=True, text=True
    ).stdout
    for name in out.split():
        m = re.fullmatch(rf"{NAME_PREFIX}(\d+)-.*", name)
        if m and not Path(f"/proc/{m.group(1)}").exists():
            subprocess.run(["buildah", "rm", name], capture_output=True)


def numba_cache_listing(root: Path, cache_dir: str) -> dict[str, tuple[int, int, bytes]]:
    """Every file of the numba cache: relative path -> (size, mtime in ns, content)."""
    base = root / cache_dir.lstrip("/")
    out = {}
    for f in sorted(base.rglob("*")):
        if f.is_file():
            st = f.stat()
            out[str(f.relative_to(base))] = (st.st_size, st.st_mtime_ns, f.read_bytes())
    return out
