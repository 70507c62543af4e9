import enum


class AcquisitionType(enum.Enum):
    FINITE = 10178
    CONTINUOUS = 10123
    HW_TIMED_SINGLE_POINT = 12522


class TerminalConfiguration(enum.Enum):
    # The names of nidaqmx >= 0.6 (older releases spelt DIFFERENTIAL, PSEUDODIFFERENTIAL).
    DEFAULT = -1
    RSE = 10083
    NRSE = 10078
    DIFF = 10106
    PSEUDO_DIFF = 12529


class VoltageUnits(enum.Enum):
    VOLTS = 10348
