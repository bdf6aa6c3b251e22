#!/usr/bin/env python3
"""The README's command reference: every command's --help as the binary prints it.
Usage: command_reference.py BINARY            print the reference
       command_reference.py BINARY --update F  rewrite it in F between the reference markers
A test (CommandReference.TheReadmeMatchesTheBinary) checks that the README holds it."""
import os
import re
import subprocess
import sys

BEGIN, END = "<!-- BEGIN COMMAND REFERENCE -->", "<!-- END COMMAND REFERENCE -->"


def help_text(binary, command):
    # The model cache's default follows $XDG_CACHE_HOME: the reference shows it so, not a home.
    env = dict(os.environ, XDG_CACHE_HOME="$XDG_CACHE_HOME")
    out = subprocess.run([binary] + ([command] if command else []) + ["--help"],
                         capture_output=True, text=True, check=True, env=env).stdout
    # The usage line names the binary as it was called: the reference says `stablegrasp`.
    out = re.sub(r"^Usage: \S+", "Usage: stablegrasp", out, count=1, flags=re.M)
    # The exit codes close every command's help; they are listed once in the README.
    return out.split("\nExit codes:")[0].rstrip() + "\n"


def commands(binary):
    top = help_text(binary, "")
    part = top.split("Subcommands:\n", 1)[1]
    return [line.split()[0] for line in part.splitlines() if re.match(r"^  \S", line)]


def reference(binary):
    blocks = []
    for c in commands(binary):
        blocks.append(f"### `stablegrasp {c}`\n\n```\n{help_text(binary, c)}```\n")
    return "\n".join(blocks)


def main():
    binary = sys.argv[1]
    text = reference(binary)
    if len(sys.argv) == 4 and sys.argv[2] == "--update":
        path = sys.argv[3]
        doc = open(path).read()
        a, b = doc.index(BEGIN) + len(BEGIN), doc.index(END)
        open(path, "w").write(doc[:a] + "\n" + text + doc[b:])
    else:
        sys.stdout.write(text)


if __name__ == "__main__":
    main()
