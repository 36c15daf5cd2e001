"""One progress bar for every long run (tqdm when installed, silent otherwise)."""

from __future__ import annotations

from typing import Any


class _Silent:
    def update(self, n: int = 1) -> None: ...

    def close(self) -> None: ...


def progress_bar(total: int, enabled: bool = True, desc: str = "", unit: str = "it", **kwargs: Any) -> Any:
    """A tqdm bar of ``total`` steps (or a silent stand-in when disabled or tqdm is missing)."""
    if not enabled:
        return _Silent()
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover
        return _Silent()
    return tqdm(total=total, desc=desc, unit=unit, **kwargs)
