"""Writing a file as jamdem's scripts do (figures.py, bench/plot_accuracy.py): at
PATH.partial, flushed and synced, then renamed over PATH, so the file at PATH is the old one
or the whole new one, and a link or a FIFO there is replaced, never written through."""
import os


def put_file(path, write, binary=False):
    """Writes path with write(file)."""
    tmp = path + ".partial"
    try:
        with open(tmp, "wb" if binary else "w", **({} if binary else {"newline": ""})) as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
