"""Display transform of previews: exposure and a highlight roll-off.

PNG and JPEG previews hold ``display(image, exposure)``, which the writer
then encodes with the sRGB curve:

1. exposure: linear values times ``2 ** exposure``;
2. roll-off: values up to :data:`KNEE` are kept as they are, so an LDR
   environment's mirror image looks like the environment; above it they
   approach 1 smoothly (``y = 1 - (1 - K) exp(-(x - K) / (1 - K))``, which
   has slope 1 at the knee), so HDR highlights such as suns do not clip
   into flat patches.

Alpha is left alone; premultiplied colour is divided by alpha before the
curve and multiplied again afterwards.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["display", "roll_off", "KNEE"]

KNEE = 0.8
"""Linear value above which highlights are compressed."""


def roll_off(values: ArrayLike) -> NDArray[np.float32]:
    """The highlight curve: identity up to :data:`KNEE`, then a smooth approach to 1.

    Negative values become 0.

    Parameters
    ----------
    values : array_like of float

    Returns
    -------
    float32 array of the same shape
    """
    x = np.maximum(np.asarray(values, dtype=np.float32), 0.0)
    span = np.float32(1.0 - KNEE)
    with np.errstate(over="ignore"):
        high = np.float32(1.0) - span * np.exp(-(x - np.float32(KNEE)) / span)
    return np.where(x <= KNEE, x, high).astype(np.float32)


def display(image: ArrayLike, exposure: float = 0.0, *, alpha: bool | None = None) -> NDArray[np.float32]:
    """Display values in [0, 1] of a linear image (before the sRGB curve).

    Parameters
    ----------
    image : (H, W, 3) or (H, W, 4) array_like
        Linear colour; a fourth channel is alpha (colour premultiplied by it).
    exposure : float
        In stops (EV): values are multiplied by ``2 ** exposure``.
    alpha : bool, optional
        Whether the last channel is alpha; default: when there are 4 channels.

    Returns
    -------
    (H, W, C) float32
        Same channels; colour premultiplied by alpha again when there is one.
    """
    image = np.asarray(image, dtype=np.float32)
    if alpha is None:
        alpha = image.ndim == 3 and image.shape[-1] == 4
    scale = np.float32(2.0 ** float(exposure))
    if not alpha:
        return roll_off(np.nan_to_num(image) * scale)
    colour, a = image[..., :-1], image[..., -1:]
    straight = np.divide(colour, a, out=np.zeros_like(colour), where=a > 0)
    shown = roll_off(np.nan_to_num(straight) * scale) * a
    return np.concatenate([shown, a], axis=-1).astype(np.float32)
