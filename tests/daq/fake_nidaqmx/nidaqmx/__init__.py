"""A stand-in for NI's `nidaqmx` package, for the tests of daq/frontends/ni_frontend.py on
machines without NI hardware or software. Only the API surface the front end uses:

    nidaqmx.Task, task.ai_channels.add_ai_voltage_chan, task.timing.cfg_samp_clk_timing,
    task.timing.samp_clk_rate, task.in_stream, task.start/stop/close,
    nidaqmx.stream_readers.AnalogMultiChannelReader(...).read_many_sample,
    nidaqmx.constants (AcquisitionType, TerminalConfiguration), nidaqmx.errors.DaqError.

The samples are fake_signal.volts(channel, index, rate): known to the tests. Environment:
    FAKE_NIDAQMX_DEVICES  devices that exist, comma-separated (default "Dev1")
    FAKE_NIDAQMX_PACED    "1" (default): reads wait for the samples as a card would; "0": not
"""
from nidaqmx.errors import DaqError
from nidaqmx.task import Task

__all__ = ["DaqError", "Task"]
