"""A track's recent samples as rows of one array, appended in time order and dropped by age.

An event rule that fits a window of samples at every frame would otherwise turn its history
into an array at every frame; this buffer keeps the rows in a preallocated array and gives the
live ones as a view. Appending is amortised O(1): when the array is full, the live rows move to
its start (or into an array twice the size).
"""

import numpy as np


class SampleBuffer:
    """A growing window of fixed-width rows (one a sample, one column the time) in one NumPy array, trimmed
    from the front by time without copying each step."""

    __slots__ = ("_end", "_rows", "_start", "_time_column")

    def __init__(self, width: int, time_column: int, capacity: int = 64) -> None:
        self._rows = np.empty((capacity, width))
        self._start = self._end = 0
        self._time_column = time_column

    def __len__(self) -> int:
        return self._end - self._start

    def append(self, row: tuple[float, ...]) -> None:
        """Add the newest row; its time must not be before the last one's."""
        if self._end == len(self._rows):
            live = self.rows
            if len(live) * 2 > len(self._rows):
                grown = np.empty((2 * len(self._rows), self._rows.shape[1]))
                grown[: len(live)] = live
                self._rows = grown
            else:
                self._rows[: len(live)] = live.copy()
            self._start, self._end = 0, len(live)
        self._rows[self._end] = row
        self._end += 1

    def drop_before(self, t: float) -> None:
        """Drop the rows older than `t`."""
        times = self._rows[self._start : self._end, self._time_column]
        self._start += int(np.searchsorted(times, t, side="left"))

    @property
    def rows(self) -> np.ndarray:
        """The live rows, oldest first: a view, valid until the next `append`."""
        return self._rows[self._start : self._end]

    def since(self, t: float) -> np.ndarray:
        """The live rows from time `t` on (a view, like `rows`)."""
        rows = self.rows
        return rows[int(np.searchsorted(rows[:, self._time_column], t, side="left")) :]

    @property
    def last(self) -> np.ndarray:
        """The newest row."""
        if self._end == self._start:
            raise IndexError("no samples")
        return self._rows[self._end - 1]
