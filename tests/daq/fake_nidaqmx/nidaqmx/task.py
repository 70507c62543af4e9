import os
import time

from nidaqmx import constants
from nidaqmx.errors import DaqError

TIMEBASE_HZ = 20e6  # sample clocks are divisors of it: the rate is coerced, as on a card


def _devices():
    return [d.strip() for d in os.environ.get("FAKE_NIDAQMX_DEVICES", "Dev1").split(",") if d.strip()]


class _Channels:
    def __init__(self, task):
        self._task = task

    def add_ai_voltage_chan(self, physical_channel, name_to_assign_to_channel="",
                            terminal_config=constants.TerminalConfiguration.DEFAULT,
                            min_val=-5.0, max_val=5.0, units=constants.VoltageUnits.VOLTS,
                            custom_scale_name=""):
        device = physical_channel.split("/")[0]
        if device not in _devices():
            raise DaqError("Device identifier is invalid.\n\nDevice Specified: %s" % device, -200220)
        if not min_val < max_val:
            raise DaqError("Maximum is less than or equal to minimum.", -200082)
        self._task.channels.append(physical_channel)


class _Timing:
    def __init__(self):
        self.samp_clk_rate = 1000.0
        self.sample_mode = constants.AcquisitionType.FINITE
        self.samp_quant_samp_per_chan = 1000

    def cfg_samp_clk_timing(self, rate, source="", active_edge=None,
                            sample_mode=constants.AcquisitionType.FINITE, samps_per_chan=1000):
        if not 0 < rate <= TIMEBASE_HZ:
            raise DaqError("Requested sample clock rate is invalid.", -200081)
        self.samp_clk_rate = TIMEBASE_HZ / max(1, round(TIMEBASE_HZ / rate))
        self.sample_mode = sample_mode
        self.samp_quant_samp_per_chan = samps_per_chan


class _InStream:
    def __init__(self, task):
        self._task = task


class Task:
    def __init__(self, new_task_name=""):
        self.name = new_task_name or "_unnamedTask<0>"
        self.channels = []
        self.ai_channels = _Channels(self)
        self.timing = _Timing()
        self.in_stream = _InStream(self)
        self.running = False
        self.position = 0  # samples per channel read so far
        self.start_clock = 0.0

    def start(self):
        if not self.channels:
            raise DaqError("Task contains no virtual channels.", -200478)
        self.running = True
        self.position = 0
        self.start_clock = time.monotonic()

    def stop(self):
        self.running = False

    def close(self):
        self.running = False

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
