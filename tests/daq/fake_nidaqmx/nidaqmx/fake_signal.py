"""The stand-in's samples: channel c (in the order the channels were added) at stream index
n, in volts. Distinct tones and offsets per channel, so a swapped or shifted channel shows."""
import numpy as np


def volts(channel, index, rate_hz):
    """index: array of sample indices; returns float64 volts, within +-0.75 V."""
    t = np.asarray(index, dtype=np.float64) / rate_hz
    return 0.5 * np.sin(2 * np.pi * 37.0 * (channel + 1) * t + 0.3 * channel) + 0.05 * (channel - 2)
