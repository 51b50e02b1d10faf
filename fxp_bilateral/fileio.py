"""Atomic, non-clobbering output: no partial or overwritten files.

* a file is written to a temporary sibling and renamed into place, with the permissions the
  umask gives a new file (0644 under umask 022);
* a folder is built as a temporary sibling ``.NAME.xxxxxxxx`` and swapped in as a whole, only
  over a folder this tool made (it holds :data:`MARKER`) or with ``--force``;
* one writer per output folder: a second run into the same folder is refused while the first
  holds its lock (``.NAME.lock`` beside it, an advisory ``flock`` that dies with its holder);
* the lock's holder removes the temporary folders of runs that died (SIGKILL) before their
  swap.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import os
import re
import shutil
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path

from .errors import UserError

__all__ = ["MARKER", "UserError", "check_out_dir", "check_png", "check_writable",
           "folder_lock", "make_marked_dir", "make_parent", "remove_stale", "replace_dir",
           "write_atomic", "write_folder", "write_with"]

#: marker file placed in folders this tool creates and may later replace as a whole
MARKER = ".fxp-bilateral"
_MARKER_TEXT = "made by fxp-bilateral; replaced as a whole on each run\n"


def umask() -> int:
    """The process's umask (read from /proc where it can be, without changing it)."""
    try:
        with open("/proc/self/status", encoding="ascii") as f:
            for line in f:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    m = os.umask(0o022)
    os.umask(m)
    return m


def make_marked_dir(path: Path) -> Path:
    """Create the folder ``path`` marked as made by this tool (so that later runs may replace
    it as a whole, e.g. ``build/vectors`` of the main job under ``vectors``)."""
    path = Path(path)
    path.mkdir(parents=True)
    (path / MARKER).write_text(_MARKER_TEXT)
    return path


def check_png(path: Path | None, option: str = "--plot") -> None:
    """A figure is written as PNG: refuse another extension in one line."""
    if path is not None and Path(path).suffix.lower() != ".png":
        raise UserError(f"{option} {path}: the plot is a PNG; give a .png file name")


class _Writing:
    """Turn an OSError while writing ``path`` into a one-line UserError naming ``path``."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def __enter__(self) -> None:
        return None

    def __exit__(self, typ: object, exc: BaseException | None, tb: object) -> None:
        if isinstance(exc, OSError) and not isinstance(exc, UserError):
            raise UserError(f"{self.path}: cannot write ({exc.strerror or exc}); check the "
                            "path, its permissions and the free space") from None


def _missing_parent(path: Path, parent: Path) -> str:
    """Why ``path`` cannot be made in ``parent``: a file in the way, or no such folder."""
    blocking = next((p for p in (parent, *parent.parents) if p.exists()), None)
    if blocking is not None and not blocking.is_dir():
        return f"{path}: {blocking} is a file, not a folder; choose another path"
    return f"{path}: folder {parent} does not exist; create it first"


def check_writable(path: Path, force: bool, what: str = "output") -> None:
    """Refuse (UserError) to overwrite an existing file without --force; parent must exist."""
    path = Path(path)
    if path.exists() and not force:
        raise UserError(f"{path}: {what} exists; pass --force to overwrite it")
    if path.exists() and path.is_dir():
        raise UserError(f"{path}: is a directory; give a file name")
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise UserError(_missing_parent(path, parent))


def write_atomic(path: Path, data: bytes | str, force: bool = False) -> None:
    """Write a file via a temporary sibling and rename (never a partial file)."""
    path = Path(path)
    check_writable(path, force)
    raw = data.encode() if isinstance(data, str) else data
    with _Writing(path):
        _write_atomic(path, raw)


def _write_atomic(path: Path, raw: bytes) -> None:
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=str(path.parent or "."))
    try:
        os.fchmod(fd, 0o666 & ~umask())  # mkstemp makes it 0600: a new file's mode instead
        with os.fdopen(fd, "wb") as f:
            f.write(raw)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def write_with(path: Path, writer: Callable[[Path], None], force: bool = False) -> None:
    """Let ``writer`` produce the file at a temporary path, then rename it into place."""
    path = Path(path)
    check_writable(path, force)
    with _Writing(path):
        tmpdir = Path(tempfile.mkdtemp(prefix=f".{path.name}.", dir=str(path.parent or ".")))
        try:
            tmp = tmpdir / path.name
            writer(tmp)
            os.replace(tmp, path)
        finally:
            shutil.rmtree(tmpdir, ignore_errors=True)


def check_out_dir(out: Path, force: bool) -> None:
    """An output folder may be replaced if this tool made it (marker) or with --force."""
    out = Path(out)
    if out.exists():
        if not out.is_dir():
            raise UserError(f"{out}: exists and is not a folder; choose another --out")
        if not (out / MARKER).exists() and any(out.iterdir()) and not force:
            raise UserError(
                f"{out}: folder exists and was not made by fxp-bilateral; "
                "pass --force to replace it or choose another --out")
    parent = out.resolve().parent
    if not parent.is_dir():
        raise UserError(_missing_parent(out, parent))


def make_parent(out: Path) -> None:
    """Create ``out``'s missing parent folder (one level: ``build/`` of ``build/vectors``),
    marked as made by this tool so that the main job may later replace it as a whole."""
    parent = Path(out).resolve().parent
    if not parent.exists() and parent.parent.is_dir():
        make_marked_dir(parent)


def _exchange(a: Path, b: Path) -> bool:
    """Swap two paths atomically (Linux renameat2 RENAME_EXCHANGE); False if unsupported."""
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        fn = libc.renameat2
    except (OSError, AttributeError):
        return False
    at_fdcwd, rename_exchange = -100, 2
    r = fn(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), rename_exchange)
    return bool(r == 0)


@contextlib.contextmanager
def folder_lock(out: Path) -> Iterator[None]:
    """Hold the output folder ``out`` for this run: ``.NAME.lock`` beside it, locked with
    ``flock`` (released when the holder exits, even by SIGKILL). A second writer gets a
    one-line UserError. Where the file system cannot lock, nothing is locked."""
    out = Path(out)
    lock = out.resolve().parent / f".{out.name}.lock"
    while True:
        fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o666 & ~umask())
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.read(fd, 32).decode(errors="replace").strip() or "?"
            os.close(fd)
            raise UserError(f"{out}: another fxp-bilateral run (pid {holder}) is writing this "
                            "folder; wait for it to finish or choose another --out") from None
        except OSError as e:
            os.close(fd)
            if e.errno not in (errno.ENOLCK, errno.ENOTSUP, errno.EOPNOTSUPP):
                raise
            yield  # no locking on this file system
            return
        # the previous holder may have removed the file between our open and our lock
        try:
            same = os.path.samestat(os.fstat(fd), os.stat(lock))
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)
    try:
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        yield
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(lock)
        os.close(fd)


def _temp_pattern(out: Path) -> re.Pattern[str]:
    """Names of the temporary siblings of ``out`` (``tempfile.mkdtemp``'s 8 characters)."""
    return re.compile(re.escape(f".{out.name}.") + r"(?:old\.)?[a-z0-9_]{8}")


def remove_stale(out: Path) -> list[str]:
    """Remove the temporary folders of runs into ``out`` that died before their swap (only
    folders this tool made; call it holding :func:`folder_lock`). Returns their names."""
    out = Path(out)
    pat = _temp_pattern(out)
    gone = []
    for p in sorted(out.resolve().parent.iterdir()):
        if pat.fullmatch(p.name) and p.is_dir() and not p.is_symlink() and \
                (p / MARKER).is_file():
            shutil.rmtree(p, ignore_errors=True)
            gone.append(p.name)
    return gone


def _marked_temp(parent: Path, prefix: str) -> Path:
    tmp = Path(tempfile.mkdtemp(prefix=prefix, dir=str(parent)))
    os.chmod(tmp, 0o777 & ~umask())
    (tmp / MARKER).write_text(_MARKER_TEXT)  # a partial folder is recognisably ours
    return tmp


def replace_dir(out: Path, builder: Callable[[Path], None], force: bool = False) -> None:
    """Build a folder in a temporary sibling, then swap it in place of ``out`` as a whole.

    The previous folder stays complete until the swap (an atomic exchange where the kernel
    has one); an interrupted run (SIGINT, SIGTERM, an error) leaves it as it was, and a
    killed one (SIGKILL) a temporary folder that the next run into ``out`` removes. One
    writer at a time (:func:`folder_lock`)."""
    out = Path(out)
    check_out_dir(out, force)
    parent = out.resolve().parent
    with _Writing(out), folder_lock(out):
        check_out_dir(out, force)
        remove_stale(out)
        tmp = _marked_temp(parent, f".{out.name}.")
        try:
            builder(tmp)
            (tmp / MARKER).write_text(_MARKER_TEXT)
            if out.exists() and _exchange(tmp, out):
                shutil.rmtree(tmp, ignore_errors=True)  # now the old folder
                return
            old = None
            if out.exists():
                old = _marked_temp(parent, f".{out.name}.old.")
                os.replace(out, old / out.name)
            try:
                os.replace(tmp, out)
            except BaseException:
                if old is not None:  # put the previous folder back
                    os.replace(old / out.name, out)
                raise
            if old is not None:
                shutil.rmtree(old, ignore_errors=True)
        finally:
            if tmp.exists():
                shutil.rmtree(tmp, ignore_errors=True)


def write_folder(out: Path, files: dict[str, bytes], force: bool = False) -> None:
    """Write ``files`` (name → bytes) as the folder ``out``, replaced as a whole."""
    def build(tmp: Path) -> None:
        for name, data in files.items():
            (tmp / name).write_bytes(data)

    replace_dir(out, build, force=force)


def cache_dir(kind: str = "yosys") -> Path | None:
    """Where results of ``kind`` are kept (``$XDG_CACHE_HOME/fxp-bilateral/<kind>``); None
    when ``FXPB_NO_CACHE`` is set."""
    if os.environ.get("FXPB_NO_CACHE"):
        return None
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "fxp-bilateral" / kind
