"""The loaded plugins of a run, called stage after stage for each frame."""

from collections.abc import Sequence

import pluggy

from traffic3d.core import hooks
from traffic3d.core.errors import PluginError
from traffic3d.core.hooks import PROJECT, StreamInfo
from traffic3d.core.runtime.config import ChosenPlugin
from traffic3d.core.runtime.frame_clock import FrameClock
from traffic3d.core.runtime.stages import DETECTOR, Stage
from traffic3d.schemas import Event, FrameMeta, Record


def construct(chosen: ChosenPlugin) -> object:
    """An instance of a chosen plugin, made from its settings; PluginError when its class
    does not take them."""
    spec = chosen.spec
    try:
        return spec.cls(chosen.settings)
    except TypeError as exc:
        raise PluginError(
            f"{chosen.stage.name} plugin '{spec.name}' ({spec.origin}) cannot be constructed from its "
            f"settings: {exc}; a plugin class takes one argument, its config_model instance"
        ) from None


class Chain:
    """A pluggy manager holding exactly the plugins of `stages`, and the calls between them.
    `plugins` are a run's (`LoadedConfig.plugins`), or those a benchmark chose for one stage
    (`choose_plugin`)."""

    def __init__(self, plugins: Sequence[ChosenPlugin], stages: Sequence[Stage]):
        self.stages = tuple(stages)
        self.pm = pluggy.PluginManager(PROJECT)
        self.pm.add_hookspecs(hooks)
        self.plugins: dict[Stage, list[object]] = {s: [] for s in self.stages}
        for chosen in plugins:
            if chosen.stage in self.plugins:
                instance = construct(chosen)
                self.pm.register(instance, name=f"{chosen.stage.name}:{chosen.spec.name}")
                self.plugins[chosen.stage].append(instance)
        self.pm.check_pending()
        # what `step` needs of each stage, read once: its hook, keyword, and how its result is read
        self._steps = [
            (getattr(self.pm.hook, s.hook), s, s.argument, s.many, s.record is Event) for s in self.stages
        ]
        self.clock = FrameClock(0.0)

    def start(self, stream: StreamInfo) -> None:
        """Tell every plugin a stream starts."""
        self.clock = FrameClock(stream.fps)
        self.pm.hook.traffic3d_stream_start(stream=stream)

    def _stamped(self, events: list[Event]) -> list[Event]:
        """The events with the media times of their first and last frames."""
        return [
            e.model_copy(
                update={"start_s": self.clock.time_s(e.start_frame), "end_s": self.clock.time_s(e.end_frame)}
            )
            for e in events
        ]

    def step(self, frame: FrameMeta, upstream: object, first: int = 0) -> list[list[Record]]:
        """Run the stages from index `first` on; return each stage's records for this frame."""
        outputs: list[list[Record]] = []
        value = upstream
        self.clock.see(frame.frame, frame.timestamp_s)
        for call, stage, argument, many, stamped in self._steps[first:]:
            result = call(**{"frame": frame, argument: value})
            if many:
                result = [record for part in result for record in part]
            elif not isinstance(result, list):
                raise TypeError(
                    f"{stage.name} plugin returned {type(result).__name__} for frame {frame.frame}, "
                    f"expected a list of {stage.record.__name__}"
                )
            if stamped and result:
                result = self._stamped(result)
            outputs.append(result)
            value = result
        return outputs

    def detect_only(self, frame: FrameMeta, image: object) -> None:
        """Feed the detector a frame and drop its output (warm-up after a resume)."""
        if self.stages and self.stages[0] is DETECTOR:
            self.step_stage(0, frame, image)

    def step_stage(self, index: int, frame: FrameMeta, upstream: object) -> list[Record]:
        """One frame through the stage at `index` alone, given its upstream records."""
        stage = self.stages[index]
        return self._steps[index][0](**{"frame": frame, stage.argument: upstream})

    def end(self, last_frame: FrameMeta | None) -> list[Event]:
        """Tell every plugin the stream ended; return the events still open."""
        parts = self.pm.hook.traffic3d_stream_end(last_frame=last_frame)
        return self._stamped([event for part in parts if part for event in part])
