"""What the figure scripts (result_figures.py, analysis_plots.py) share: their figures written
under temporary names beside their own and renamed into place once every one is written, so
that a failure leaves the old figures as they were and no part of the new ones; and a failure
said in one line with an exit code of its own, never a traceback (docs/reliability.md)."""
import os
import sys

DRAWING_FAILED = 4  # the exit code radar reads as "the script said why" (apps/cmd_figures.cpp)


def save_all(figures, dpi):
    """figures: (matplotlib figure, final path) pairs, written as PNG."""
    temps = []
    try:
        for fig, path in figures:
            if os.path.isdir(path):  # found now, not after the other figures were renamed
                raise IsADirectoryError(f"{path} is a folder")
            folder, name = os.path.split(path)
            temps.append(os.path.join(folder, f".{name}.tmp-{os.getpid()}"))
            try:
                fig.savefig(temps[-1], dpi=dpi, format="png")
            except OSError as e:  # named by the figure's own name, not the temporary's
                raise OSError(f"{path}: cannot write: {e.strerror or e}") from None
        for tmp, (_, path) in zip(temps, figures):
            os.replace(tmp, path)
    finally:
        for tmp in temps:
            if os.path.exists(tmp):
                os.remove(tmp)


def run(main, name):
    """Exits with main()'s code; an exception is one line on stderr and DRAWING_FAILED."""
    try:
        code = main()
    except Exception as e:  # noqa: BLE001 - every failure is one line, whatever raised it
        reason = str(e) or type(e).__name__
        print(f"{name}: the figures could not be drawn: {reason}".splitlines()[0], file=sys.stderr)
        code = DRAWING_FAILED
    sys.exit(code)
