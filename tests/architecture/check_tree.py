#!/usr/bin/python3
"""The rules the tree keeps (docs/architecture.md), checked on the sources:

- no source file over 600 lines, no function over 100 lines without a reason written in the
  comment above it (a comment that says why it is long, with the words "100 lines");
- libradar's stage folders include only folders below them (the order of the chain), and
  libradar includes nothing of daq/, calibration/, bench/ or apps/; daq/ and calibration/
  nothing of each other, of bench/ or of apps/;
- threads only in libradar/process/ (and base/fftw's planner lock), sockets only in daq/;
- each subcommand of apps/ under 200 lines.

    check_tree.py SOURCE_DIR [--list]   exit 1 naming every breach (--list: every function over 60 lines)
"""
import pathlib, re, sys

# libradar's folders in the order of the chain: each may include itself and those before it.
STAGES = ["base", "recording", "iq", "phase", "locate", "fit", "sim", "files", "dem", "process"]
TOP = ["libradar", "daq", "calibration", "bench", "apps", "python"]
MAY_INCLUDE = {  # top folder -> top folders it may include
    "libradar": {"libradar"},
    "daq": {"libradar", "daq"},
    "calibration": {"libradar", "calibration"},
    "bench": {"libradar", "daq", "calibration", "bench"},
    "apps": {"libradar", "daq", "calibration", "bench", "apps"},
    "python": {"libradar", "python"},
}
MAX_FILE, MAX_FUNCTION, MAX_COMMAND = 600, 100, 200
HEX = set("0123456789abcdefABCDEF")
THREADS = re.compile(r"#include\s*<(thread|mutex|condition_variable|future|shared_mutex)>")
SOCKETS = re.compile(r"#include\s*<(boost/asio[^>]*|boost/beast[^>]*|sys/socket\.h|netinet/[^>]*)>")


def strip(text: str) -> str:
    """Comments, string and character literals blanked (newlines kept, so lines still count)."""
    out, i, n = [], 0, len(text)
    while i < n:
        c = text[i]
        if text.startswith("//", i):
            j = text.find("\n", i)
            j = n if j < 0 else j
            out.append(" " * (j - i)); i = j
        elif text.startswith("/*", i):
            j = text.find("*/", i + 2)
            j = n if j < 0 else j + 2
            out.append(re.sub(r"[^\n]", " ", text[i:j])); i = j
        elif text.startswith('R"', i):
            m = re.match(r'R"([^(\s]*)\(', text[i:])
            end = text.find(")" + m.group(1) + '"', i) if m else -1
            j = n if end < 0 else end + len(m.group(1)) + 2
            out.append(re.sub(r"[^\n]", " ", text[i:j])); i = j
        elif c == "'" and i > 0 and text[i - 1] in HEX and i + 1 < n and text[i + 1] in HEX:
            out.append(c); i += 1  # a digit separator (1'000'000), not a character literal
        elif c in "\"'":
            j = i + 1
            while j < n and text[j] != c:
                j += 2 if text[j] == "\\" else 1
            out.append(c + " " * (j - i - 1) + c); i = j + 1
        else:
            out.append(c); i += 1
    return "".join(out)


SCOPE = re.compile(r"\b(namespace|class|struct|union|enum)\b[^;{}()]*$|extern\s*$")
BODY = re.compile(r"(\)|\bconst|\bnoexcept|\boverride|\bfinal|\bmutable|->\s*[\w:<>,\s*&]+)\s*$")


def functions(text: str):
    """(name, first line, line count) of every function defined at namespace or class scope."""
    s = strip(text)
    stack, found = [], []  # stack of "scope" | "function" | "other"
    line = 1
    for i, c in enumerate(s):
        if c == "\n":
            line += 1
        elif c == "{":
            before = s[max(0, i - 300):i]
            head = before[before.rfind(";") + 1:] if ";" in before else before
            head = head[max(head.rfind("}"), head.rfind("{")) + 1:] if stack and stack[-1] != "scope" else head
            if all(k == "scope" for k in stack) and SCOPE.search(head.split("\n")[-1] if "\n" in head else head):
                stack.append("scope")
            elif all(k == "scope" for k in stack) and (BODY.search(before) or re.search(r"\)\s*:\s*[^;]*$", head)):
                m = re.search(r"([~\w:]+(?:operator\W+)?)\s*\([^()]*(\([^()]*\)[^()]*)*\)[^()]*$", head)
                stack.append(("function", m.group(1) if m else "?", line))
            else:
                stack.append("other")
        elif c == "}" and stack:
            top = stack.pop()
            if isinstance(top, tuple):
                found.append((top[1], top[2], line - top[2] + 1))
    return found


def reason_above(lines, first_line):
    """The comment block just above a function says why it is long."""
    i, comment = first_line - 2, []
    while i >= 0 and (lines[i].strip().startswith("//") or lines[i].strip().startswith("template")
                      or not lines[i].strip().endswith((";", "}", "{")) and lines[i].strip()):
        comment.append(lines[i]); i -= 1
    return "100 lines" in " ".join(comment)


def main():
    src = pathlib.Path(sys.argv[1])
    listing = "--list" in sys.argv
    breaches = []
    for top in TOP:
        for p in sorted((src / top).rglob("*")):
            if p.suffix not in {".cpp", ".h", ".py", ".in"} or not p.is_file() or "dashboard/" in str(p):
                continue
            rel = p.relative_to(src)
            text = p.read_text()
            lines = text.split("\n")
            if len(lines) - 1 > MAX_FILE:
                breaches.append(f"{rel}: {len(lines) - 1} lines (at most {MAX_FILE})")
            if top == "apps" and p.name.startswith("cmd_") and len(lines) - 1 > MAX_COMMAND:
                breaches.append(f"{rel}: a subcommand of {len(lines) - 1} lines (at most {MAX_COMMAND}: apps only parse and print)")
            if p.suffix == ".py":
                continue
            for name, first, count in functions(text):
                if listing and count > 60:
                    print(f"{rel}:{first}: {name} {count} lines")
                if count > MAX_FUNCTION and not reason_above(lines, first):
                    breaches.append(f"{rel}:{first}: {name} is {count} lines (at most {MAX_FUNCTION}, or a reason above it)")
            for n, l in enumerate(lines, 1):
                m = re.match(r'\s*#include\s*"(\w+)/([\w/.]+)"', l)
                if m and m.group(1) in MAY_INCLUDE and m.group(1) not in MAY_INCLUDE[top]:
                    breaches.append(f"{rel}:{n}: {top}/ includes {m.group(1)}/{m.group(2)}")
                if m and top == "libradar" and m.group(1) == "libradar":
                    own = rel.parts[1] if len(rel.parts) > 2 else None
                    other = m.group(2).split("/")[0]
                    if own in STAGES and other in STAGES and STAGES.index(other) > STAGES.index(own):
                        breaches.append(f"{rel}:{n}: libradar/{own}/ includes libradar/{m.group(2)}, a later stage")
                if THREADS.match(l) and top == "libradar" and rel.parts[1] != "process" and not p.stem == "fftw":
                    breaches.append(f"{rel}:{n}: threads below libradar/process/ ({l.strip()})")
                if SOCKETS.match(l) and top not in {"daq", "apps"}:
                    breaches.append(f"{rel}:{n}: sockets outside daq/ ({l.strip()})")
    for b in breaches:
        print("tree: " + b, file=sys.stderr)
    if breaches:
        sys.exit(1)
    print("tree: every rule kept")


if __name__ == "__main__":
    main()
