"""The result of ``wheelbot.simulate``: output columns by name, the summary
of ``wheelbot simulate --summary-json`` and its flights."""

from __future__ import annotations

import json
from typing import Any, Dict, List, Sequence

import numpy as np

__all__ = ["SimResult"]


class SimResult:
    """One run on the output grid ``k * output_interval`` plus a row at
    each located event, as ``wheelbot simulate`` writes its CSV.

    ``res["y"]`` is a column (a read-only float64 array), ``res.t`` the
    time column, ``res.event`` the event name of each row (``""`` on grid
    rows), ``res.summary`` the summary dict, ``res.flights`` its flights.
    """

    def __init__(self, raw: Dict[str, Any]) -> None:
        self._names: List[str] = list(raw["names"])
        data = np.asarray(raw["data"])
        data.setflags(write=False)
        self._data = data
        self._index = {n: i for i, n in enumerate(self._names)}
        self.event: np.ndarray = np.asarray(raw["event"], dtype=object)
        self.summary: Dict[str, Any] = json.loads(raw["summary"])

    @property
    def names(self) -> List[str]:
        """Column names: ``time``, the real outputs, ``phase``, ``jumps``,
        ``landings`` (``wheelbot.OUTPUTS``)."""
        return list(self._names)

    @property
    def t(self) -> np.ndarray:
        """The ``time`` column (s)."""
        return self["time"]

    @property
    def flights(self) -> List[Dict[str, Any]]:
        """One dict per flight (lift-off or bounce to landing), in order."""
        return list(self.summary["flights"])

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self._data[self._index[name]]
        except KeyError:
            raise KeyError(
                f"no output {name!r}; outputs: {', '.join(self._names)}"
            ) from None

    def __contains__(self, name: object) -> bool:
        return name in self._index

    def __len__(self) -> int:
        return int(self._data.shape[1])

    def keys(self) -> Sequence[str]:
        return self.names

    def to_pandas(self) -> Any:
        """The rows as a ``pandas.DataFrame`` (the CSV's columns, ``event``
        included). Needs pandas."""
        try:
            import pandas as pd
        except ImportError as e:  # pragma: no cover - depends on the env
            raise ImportError("SimResult.to_pandas() needs pandas: pip install pandas") from e
        cols: Dict[str, Any] = {n: self[n] for n in self._names}
        for n in ("phase", "jumps", "landings"):
            cols[n] = cols[n].astype(np.int64)
        cols["event"] = self.event
        return pd.DataFrame(cols)

    def __repr__(self) -> str:
        s = self.summary
        return (
            f"SimResult({len(self)} rows, end_time={s['end_time']}, "
            f"liftoff_time={s['liftoff_time']}, jumps={s['jumps']})"
        )
