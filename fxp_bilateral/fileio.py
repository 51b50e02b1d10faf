"""Atomic, non-clobbering output (DEVELOPERS "The bar": no partial or overwritten files)."""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Callable
from pathlib import Path

from .errors import UserError

#: marker file placed in folders this tool creates and may later replace as a whole
MARKER = ".fxp-bilateral"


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


def check_writable(path: Path, force: bool, what: str = "output") -> None:
    """Refuse (UserError) to overwrite an existing file without --force; parent must exist."""
    path = Path(path)
    if path.exists() and not force:
        raise UserError(f"{path}: {what} exists; pass --force to overwrite it")
    if path.exists() and path.is_dir():
        raise UserError(f"{path}: is a directory; give a file name")
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise UserError(f"{path}: folder {parent} does not exist; create it first")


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
        raise UserError(f"{out}: parent folder {parent} does not exist; create it first")


def make_parent(out: Path) -> None:
    """Create ``out``'s missing parent folder (one level: ``build/`` of ``build/vectors``),
    marked as made by this tool so that the main job may later replace it as a whole."""
    parent = Path(out).resolve().parent
    if not parent.exists() and parent.parent.is_dir():
        parent.mkdir()
        (parent / MARKER).write_text("made by fxp-bilateral; replaced as a whole on each run\n")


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


def replace_dir(out: Path, builder: Callable[[Path], None], force: bool = False) -> None:
    """Build a folder in a temporary sibling, then swap it in place of ``out`` as a whole.

    The previous folder stays complete until the swap (an atomic exchange where the kernel
    has one); an interrupted run (SIGINT, SIGTERM, an error) leaves it as it was."""
    out = Path(out)
    check_out_dir(out, force)
    parent = out.resolve().parent
    with _Writing(out):
        tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=str(parent)))
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o777 & ~umask)
        try:
            builder(tmp)
            (tmp / MARKER).write_text("made by fxp-bilateral; replaced as a whole on each run\n")
            if out.exists() and _exchange(tmp, out):
                shutil.rmtree(tmp, ignore_errors=True)  # now the old folder
                return
            old = None
            if out.exists():
                old = Path(tempfile.mkdtemp(prefix=f".{out.name}.old.", dir=str(parent)))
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
