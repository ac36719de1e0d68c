"""The output rules of nlinkrl's C++ writer (docs/reliability.md "Files", src/util/atomic_file.cpp)
for the drawing scripts (tools/animate.py, tools/plot_zone.py), which hand a path to Pillow,
ffmpeg or matplotlib:

- a regular file (or a new one) is replaced atomically: drawn to a temporary beside it,
  fsync'ed, renamed over it, the directory fsync'ed; the temporary is removed on every failure;
- a symlink is kept and the file it points to is replaced (a dangling link: its target is
  created); a link to a device is written through;
- a character device, FIFO or socket (/dev/null, /dev/full) is written to, never replaced;
- a directory is refused.

Any failure is an OutputError whose text is one line: "cannot write 'PATH': REASON".
"""
import errno
import os
import stat
import tempfile


class OutputError(Exception):
    pass


def _reason(e):
    return e.strerror or str(e)


def resolve(path):
    """('replace', target) or ('through', target) for an output path; OutputError for a directory."""
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        return "replace", path
    except OSError as e:
        raise OutputError(f"cannot write '{path}': {_reason(e)}")
    target = path
    if stat.S_ISLNK(st.st_mode):
        link = os.readlink(path)
        target = link if os.path.isabs(link) else os.path.join(os.path.dirname(path) or ".", link)
        target = os.path.realpath(target)
        try:
            st = os.stat(target)
        except FileNotFoundError:
            return "replace", target  # a dangling link: its target is created
        except OSError as e:
            raise OutputError(f"cannot write '{path}': {_reason(e)}")
    if stat.S_ISDIR(st.st_mode):
        raise OutputError(f"cannot write '{path}': it is a directory")
    if stat.S_ISREG(st.st_mode):
        return "replace", target
    return "through", target


def _copy_into(source, target, shown):
    try:
        fd = os.open(target, os.O_WRONLY | os.O_CLOEXEC)
    except OSError as e:
        raise OutputError(f"cannot write '{shown}': {_reason(e)}")
    try:
        with open(source, "rb") as f:
            while True:
                block = f.read(1 << 20)
                if not block:
                    break
                view = memoryview(block)
                while view:
                    n = os.write(fd, view)
                    view = view[n:]
    except OSError as e:
        raise OutputError(f"error while writing '{shown}': {_reason(e)}")
    finally:
        try:
            os.close(fd)
        except OSError:
            pass


def write_output(path, draw, temporary=None):
    """Calls draw(tmp_path) to write the output to a temporary file, then puts it at `path` by
    the rules above. `temporary` (e.g. the name nlinkrl gives, which it removes if the script
    is killed) is used when it lies beside the file to replace; otherwise the temporary is
    TARGET.tmp.PID, as the C++ writer names it. Raises OutputError (one line)."""
    how, target = resolve(path)
    if how == "replace":
        beside = os.path.dirname(os.path.abspath(target))
        if temporary and os.path.dirname(os.path.abspath(temporary)) == beside:
            tmp = temporary
        else:
            tmp = f"{target}.tmp.{os.getpid()}"
    elif temporary:
        tmp = temporary
    else:
        handle, tmp = tempfile.mkstemp(prefix=".nlinkrl-output-")
        os.close(handle)
    try:
        try:
            draw(tmp)
            if how == "through":
                _copy_into(tmp, target, path)
                return
            with open(tmp, "rb+") as f:
                os.fsync(f.fileno())
            os.replace(tmp, target)
        except OutputError:
            raise
        except OSError as e:
            if e.errno == errno.EISDIR:
                raise OutputError(f"cannot write '{path}': it is a directory")
            raise OutputError(f"cannot write '{path}': {_reason(e)}")
        try:
            dfd = os.open(os.path.dirname(os.path.abspath(target)), os.O_RDONLY | os.O_DIRECTORY)
            try:
                os.fsync(dfd)  # best effort, as the C++ writer
            except OSError:
                pass
            finally:
                os.close(dfd)
        except OSError:
            pass
    finally:
        if os.path.lexists(tmp):
            try:
                os.remove(tmp)
            except OSError:
                pass
