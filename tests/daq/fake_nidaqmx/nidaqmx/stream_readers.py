import os
import time

import numpy as np

from nidaqmx import constants, fake_signal
from nidaqmx.errors import DaqError


class AnalogMultiChannelReader:
    def __init__(self, task_in_stream):
        self._task = task_in_stream._task

    def read_many_sample(self, data, number_of_samples_per_channel=-1, timeout=10.0):
        """Fills data[channel, sample] (float64, C order) in volts; returns the samples read."""
        task = self._task
        n = number_of_samples_per_channel
        if not task.running:
            raise DaqError("The task is not running.", -200474)
        if data.shape != (len(task.channels), n) or data.dtype != np.float64:
            raise DaqError("Read buffer has the wrong shape or type.", -200229)
        rate = task.timing.samp_clk_rate
        # A test's overrun, once the file it names exists: when the test has seen data arrive.
        overrun_file = os.environ.get("FAKE_NIDAQMX_OVERRUN_FILE", "")
        if overrun_file and os.path.exists(overrun_file):
            raise DaqError("The application is not able to keep up with the acquisition.", -200279)
        if os.environ.get("FAKE_NIDAQMX_PACED", "1") != "0":
            # A continuous task's buffer holds samp_quant_samp_per_chan samples: a reader that
            # falls further behind loses samples, and DAQmx says so (error -200279).
            produced = (time.monotonic() - task.start_clock) * rate
            if task.timing.sample_mode == constants.AcquisitionType.CONTINUOUS and \
                    produced - task.position > task.timing.samp_quant_samp_per_chan:
                raise DaqError("The application is not able to keep up with the acquisition.", -200279)
            wait = (task.position + n) / rate - (time.monotonic() - task.start_clock)
            if wait > timeout:
                raise DaqError("Wait Until Done did not indicate that the task was done within the specified timeout.", -200560)
            if wait > 0:
                time.sleep(wait)
        index = np.arange(task.position, task.position + n)
        for c in range(len(task.channels)):
            data[c, :] = fake_signal.volts(c, index, rate)
        task.position += n
        return n
