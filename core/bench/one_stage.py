"""One stage of the chain on its own, for a benchmark that measures a component (a detector's
recall, a tracker's MOTA, the projector's accuracy, an event plugin's cost) without the cost of
the others: its plugins are chosen by name and settings as a run config chooses them
(`choose_plugin`), and called through pluggy as a run calls them (`Chain`)."""

from pathlib import Path
from typing import Any, TypeVar, cast

from traffic3d.core.hooks import StreamInfo
from traffic3d.core.runtime.chain import Chain
from traffic3d.core.runtime.config import choose_plugin
from traffic3d.core.runtime.stages import Stage
from traffic3d.schemas import FrameMeta, Record

R = TypeVar("R", bound=Record)


def stage_chain(stage: Stage, plugins: dict[str, dict[str, Any]], stream: StreamInfo, origin: str) -> Chain:
    """A chain of `stage` alone holding `plugins` ({name: settings}), started on `stream`: each
    frame's records come from `chain.step(frame, upstream)[0]`, the open ones from `chain.end`."""
    chosen = [choose_plugin(stage, name, plugins, origin, Path.cwd()) for name in plugins]
    chain = Chain(chosen, [stage])
    chain.start(stream)
    return chain


def stage_step(chain: Chain, frame: FrameMeta, upstream: object, record: type[R]) -> list[R]:
    """One frame through a `stage_chain`: its stage's records, which the chain checked are a list
    (`record` is the stage's record type, for the reader's type checker)."""
    return cast(list[R], chain.step(frame, upstream)[0])
