class DaqError(Exception):
    """As nidaqmx's: a multi-line message, the status code and the task's name."""

    def __init__(self, message, error_code, task_name=""):
        super().__init__("%s\n\nStatus Code: %d" % (message, error_code))
        self.error_code = error_code
        self.task_name = task_name
