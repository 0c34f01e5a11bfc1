"""Output paths checked before any work, and atomic writes.

:func:`check_output` runs before a command starts its work (a ``-o`` that is a
folder, in an unwritable place or under a file such as ``/dev/null/x`` is refused at
once with exit 2, not after a recording or a rehearsal). :func:`atomic_write` writes
to a hidden temporary file beside the target and renames it over the target, so a
reader never sees half a file, and the temporary file is removed when anything fails
(no stale ``.tmp`` left behind).

Every temporary file is created 0600 under a fresh random name (``O_EXCL``: never a fixed
``.tmp`` name, so a planted symlink is never followed) and gets its final permissions just
before the rename. Those are the user's: a file written over keeps the permissions it had, a
new one gets what the umask gives any new file (a motif, a preview, a plot a colleague may
read), unless ``mode`` says otherwise. The show's own files are private: :func:`private_folder`
makes the state folder 0700 (another user on the laptop cannot list, read or plant files in it)
and its writers pass ``mode=PRIVATE`` (0600).
"""
from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path

from .errors import UserError

PRIVATE = 0o600   # the show's state, its secret, its recordings


def _umask() -> int:
    old = os.umask(0o022)
    os.umask(old)
    return old


_UMASK = _umask()   # read once: os.umask can only be read by setting it


def final_mode(path, mode: int | None = None) -> int:
    """The permissions a file written to ``path`` ends with: ``mode`` when given; else those of
    the file it replaces; else a new file's under the umask (0o666 & ~umask)."""
    if mode is not None:
        return mode
    try:
        st = os.stat(path)
    except OSError:
        return 0o666 & ~_UMASK
    import stat

    return stat.S_IMODE(st.st_mode) if stat.S_ISREG(st.st_mode) else 0o666 & ~_UMASK


def _first_existing(path: Path) -> Path:
    p = path
    while not p.exists() and p != p.parent:
        p = p.parent
    return p


def check_output(path, flag: str = "-o", suffixes=None, folder: bool = False) -> Path:
    """Refuse (:class:`UserError`) an output path that cannot be written; return it as a Path.

    ``suffixes``: the endings allowed (e.g. ``(".csv", ".npy")``). ``folder``: the path is a
    folder to create (``--workdir``). Missing parent folders are fine (they are created on
    writing) as long as the nearest existing one is a writable folder.
    """
    if path is None:
        return None
    text = str(path)
    if not text.strip() or any(ord(ch) < 32 for ch in text):
        raise UserError(f"{flag} {text!r}: give a file name without control characters")
    path = Path(text)
    if not folder and path.is_dir():
        raise UserError(f"{flag} {path}: is a folder; give a file name inside it (e.g. "
                        f"{path / ('out' + (suffixes[0] if suffixes else ''))})")
    if suffixes and not folder and path.suffix.lower() not in suffixes:
        raise UserError(f"{flag} {path}: give a {' or '.join(suffixes)} file")
    if folder:
        if path.exists() and not path.is_dir():
            raise UserError(f"{flag} {path}: is a file, not a folder; give a folder (it is created if missing)")
    elif path.exists() and not os.access(path, os.W_OK):
        raise UserError(f"{flag} {path}: cannot be written (permission denied); choose another place")
    base = _first_existing(path if folder else path.parent)
    if not base.is_dir():
        raise UserError(f"{flag} {path}: {base} is a file, not a folder; choose a path in a folder")
    if not os.access(base, os.W_OK | os.X_OK):
        raise UserError(f"{flag} {path}: cannot write in {base} (permission denied); choose another place")
    return path


def private_folder(path) -> Path:
    """Create ``path`` (and its parents) and make it 0700 (the show's state folder); returns it.

    A folder owned by another user is refused: the show's state and secrets never live where
    someone else can swap them."""
    path = Path(path)
    path.mkdir(parents=True, exist_ok=True, mode=0o700)
    st = path.lstat()
    if path.is_symlink() or not path.is_dir():
        raise UserError(f"{path}: is not a folder of its own (a symlink or a file); give another state folder")
    if st.st_uid != os.getuid():
        raise UserError(f"{path}: belongs to another user (uid {st.st_uid}); give a state folder of your own")
    if st.st_mode & 0o077:
        os.chmod(path, 0o700)
    return path


@contextlib.contextmanager
def atomic_path(path, mode: int | None = None, durable: bool = False):
    """``with atomic_path(p) as tmp:`` write ``tmp``; on success it replaces ``p``, on failure it is removed.

    ``tmp`` is created 0600 under a random name; the file ends with :func:`final_mode`;
    ``durable`` fsyncs the file and its folder (power loss keeps the old or the new file)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        os.chmod(tmp, final_mode(path, mode))
        if durable:
            fd = os.open(tmp, os.O_RDONLY | os.O_NOFOLLOW)
            try:
                os.fsync(fd)
            finally:
                os.close(fd)
        os.replace(tmp, path)
        if durable:
            _fsync_dir(path.parent)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def _fsync_dir(folder: Path):
    """Make a rename in ``folder`` durable (the directory entry reaches the disk)."""
    fd = os.open(folder, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def atomic_write_text(path, text: str, encoding: str = "utf-8", mode: int | None = None,
                      durable: bool = False) -> Path:
    """Write ``text`` to ``path`` atomically (see :func:`atomic_path`); returns the path."""
    return atomic_write_bytes(path, text.encode(encoding), mode=mode, durable=durable)


def atomic_write_bytes(path, data: bytes, mode: int | None = None, durable: bool = False) -> Path:
    """Write ``data`` to ``path`` atomically (as :func:`atomic_path`: a fresh random name, created
    ``O_EXCL | O_NOFOLLOW`` 0600, given :func:`final_mode`, renamed over the target; removed on
    failure); returns the path."""
    import secrets

    path = Path(path)
    if not path.parent.is_dir():
        path.parent.mkdir(parents=True, exist_ok=True)
    global _TAG
    for _ in range(100):
        # a name no one can guess (random per process, kept while it works: renaming the same name over
        # and over is cheap for the file system), created O_EXCL | O_NOFOLLOW: a planted file or
        # symlink is never written through, a fresh name is drawn instead
        tmp = path.with_name(f".{path.name}.{_TAG}.tmp")
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW | os.O_CLOEXEC, 0o600)
            break
        except FileExistsError:
            _TAG = secrets.token_hex(6)
    else:
        raise FileExistsError(f"{path.parent}: no free temporary name")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            os.fchmod(f.fileno(), final_mode(path, mode))
            if durable:
                f.flush()
                os.fsync(f.fileno())
        os.replace(tmp, path)
        if durable:
            _fsync_dir(path.parent)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    return path


_TAG = os.urandom(6).hex()


def open_private_log(path):
    """Open ``path`` for appending, 0600, never through a symlink (the show log); a text file object."""
    fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT | os.O_NOFOLLOW | os.O_CLOEXEC, 0o600)
    if os.fstat(fd).st_mode & 0o077:
        os.fchmod(fd, 0o600)
    return os.fdopen(fd, "a", encoding="utf-8")


def read_text_bounded(path, limit: int, what: str = "file", error=UserError) -> str:
    """Read a UTF-8 text file of at most ``limit`` bytes (a clear error beyond, or when unreadable)."""
    path = Path(path)
    try:
        size = path.stat().st_size
        if size > limit:
            raise error(f"{path}: {size} bytes, more than the {limit} a {what} may hold; is this the right file?")
        with path.open("rb") as f:
            data = f.read(limit + 1)
    except FileNotFoundError:
        raise error(f"{path}: no such {what}") from None
    except IsADirectoryError:
        raise error(f"{path}: is a folder; give a {what}") from None
    except OSError as e:
        raise error(f"{path}: cannot be read ({e.strerror or e})") from None
    if len(data) > limit:
        raise error(f"{path}: more than the {limit} bytes a {what} may hold; is this the right file?")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        raise error(f"{path}: not UTF-8 text (byte {e.start}); save it as UTF-8") from None


def write_verified(out, write, verify):
    """Write ``out`` only if what was written passes: ``write(tmp)`` writes a file beside ``out``
    under a name no one can guess, ``verify(tmp)`` reads it back and returns a report with ``ok``;
    only an ``ok`` file is moved into place, anything else is removed. Returns the report."""
    import secrets

    out = Path(out)
    tmp = out.with_name(f".{out.stem}.{secrets.token_hex(6)}.checking{out.suffix}")
    try:
        write(tmp)
        report = verify(tmp)
        if report.ok:
            os.replace(tmp, out)
    finally:
        tmp.unlink(missing_ok=True)
    return report


def cache_root() -> Path:
    """The kit's cache (beat grids, rendered song loops): ``$BREATHLESS_CACHE`` or ``~/.cache/breathless-kit``."""
    import os

    return Path(os.environ.get("BREATHLESS_CACHE") or Path.home() / ".cache" / "breathless-kit")
