"""The processes a run started, read from Linux's /proc: what the kill benchmark and the tests
use to prove that nothing outlives a killed run."""

from pathlib import Path


def descendants(pid: int) -> set[int]:
    """Every process below `pid` (children, their children, ...); empty where /proc has none."""
    found, todo = set(), [pid]
    while todo:
        p = todo.pop()
        try:
            children = Path(f"/proc/{p}/task/{p}/children").read_text().split()
        except OSError:
            continue
        for c in map(int, children):
            found.add(c)
            todo.append(c)
    return found


def alive(pid: int) -> bool:
    """Whether `pid` is a running process (a zombie waiting to be reaped is not)."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().split()[2] != "Z"
    except OSError:
        return False


def shared_memory_segments() -> set[Path]:
    """Python's shared-memory blocks and queue semaphores in /dev/shm."""
    shm = Path("/dev/shm")
    return {*shm.glob("psm_*"), *shm.glob("sem.mp-*")} if shm.is_dir() else set()
