#!/usr/bin/env python3
"""Lists the functions of src/ longer than a limit (150 lines by default), outside tests.

A function is counted from its `fn` line to its closing brace (matched by brace depth, skipping
strings, chars and comments); `#[cfg(test)]` modules are skipped. A function whose doc comment
says `fused numerical kernel` is listed apart, as allowed. Exit status 1 when any other is
over the limit. Usage: python3 .ci/long_functions.py [LIMIT]
"""
import pathlib
import re
import sys

LIMIT = int(sys.argv[1]) if len(sys.argv) > 1 else 150
FN = re.compile(r"^\s*(pub(\([^)]*\))?\s+)?(const\s+)?(unsafe\s+)?(extern\s+\"C\"\s+)?fn\s+(\w+)")


def strip(line, state):
    """The line without comments, strings and chars; `state` carries a block comment."""
    out, i = [], 0
    while i < len(line):
        if state["block"]:
            j = line.find("*/", i)
            if j < 0:
                return "".join(out)
            state["block"], i = False, j + 2
            continue
        c = line[i]
        if line.startswith("//", i):
            break
        if line.startswith("/*", i):
            state["block"], i = True, i + 2
            continue
        if c == '"':
            j = i + 1
            while j < len(line) and line[j] != '"':
                j += 2 if line[j] == "\\" else 1
            i = j + 1
            continue
        if c == "'" and re.match(r"'(\\.|[^\\'])'", line[i:]):
            i += len(re.match(r"'(\\.|[^\\'])'", line[i:]).group(0))
            continue
        out.append(c)
        i += 1
    return "".join(out)


def has_body(sig):
    """Whether the signature text reaches `{` before a `;` outside brackets (a declaration)."""
    level = 0
    for c in sig:
        if c in "([":
            level += 1
        elif c in ")]":
            level -= 1
        elif level == 0 and c == "{":
            return True
        elif level == 0 and c == ";":
            return False
    return False


def functions(path):
    lines = path.read_text().split("\n")
    state = {"block": False}
    depth, skip_below, found, stack = 0, None, [], []
    cfg_test = False
    for n, raw in enumerate(lines):
        code = strip(raw, state)
        if raw.strip().startswith("#[cfg(test)]"):
            cfg_test = True
        m = FN.match(code)
        if m and skip_below is None and has_body(
            code[m.end() :] + "".join(strip(x, {"block": False}) for x in lines[n + 1 : n + 40])
        ):
            doc = []
            k = n - 1
            while k >= 0 and (lines[k].strip().startswith("///") or lines[k].strip().startswith("#[")):
                doc.append(lines[k])
                k -= 1
            stack.append((m.group(6), n, depth, "fused numerical kernel" in " ".join(doc)))
        if cfg_test and re.match(r"\s*(pub\s+)?mod\s+\w+", code) and skip_below is None:
            skip_below = depth
            cfg_test = False
        elif code.strip() and not code.strip().startswith("#"):
            cfg_test = cfg_test and not code.strip()
        for c in code:
            if c == "{":
                depth += 1
            elif c == "}":
                depth -= 1
                if stack and depth == stack[-1][2]:
                    name, start, _, allowed = stack.pop()
                    if skip_below is None:
                        found.append((name, start + 1, n - start + 1, allowed))
                if skip_below is not None and depth == skip_below:
                    skip_below = None
    return found


def main():
    over = []
    for path in sorted(pathlib.Path("src").rglob("*.rs")):
        for name, line, length, allowed in functions(path):
            if length > LIMIT:
                over.append((length, f"{path}:{line}", name, allowed))
    bad = 0
    for length, at, name, allowed in sorted(over, reverse=True):
        note = " (fused numerical kernel, allowed)" if allowed else ""
        print(f"{length:5d} lines  {at}  {name}{note}")
        bad += not allowed
    print(f"{bad} function(s) over {LIMIT} lines outside tests")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
