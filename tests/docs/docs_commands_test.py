#!/usr/bin/env python3
"""Every command the documentation shows exists, and every link leads somewhere.

    docs_commands_test.py ASE_CLIENT ASERED

Reads README.md and docs/*.md (paths relative to the repository root, found
from this file's place: tests/docs/). Two checks:

1. Commands. From every fenced code block (```sh, ```, ```ini ...; not json,
   cpp or cmake) it takes the command lines of ase-client and asered (also
   build/ase-client, /usr/bin/asered, after `$ `, after `&&` or `;`, after
   VAR=value assignments), with their `\\` continuations, and in a synopsis
   block (no language) the indented lines under them: an entry at indent <= 4
   that starts with a subcommand (or `sub1|sub2`, or `sub1 X | sub2 Y`) is
   that subcommand's synopsis, a deeper line continues the entry above. The
   subcommand is the first word after ase-client that is not an option or the
   value of a global option that takes one (--domain N, --server ID,
   --timeout S, ..., read from `ase-client --help`). Every option on the line
   (--long, or a one-letter -o) must be mentioned by `ase-client SUB --help`
   or `ase-client --help` (global options may follow the subcommand), or by
   `asered --help` for the server. Placeholders and [brackets] are fine:
   only options and subcommand names are checked. A first word that is an
   upper-case placeholder (COMMAND) means global options only.
   Inline `code` in the prose is checked the same way when it starts with one
   of the programs; misspellings shown on purpose (the "did you mean" answer)
   are listed in DELIBERATE.
2. Links. Every relative link target `](path)` or `](path#anchor)` outside
   code exists (relative to the page), and an anchor into a Markdown page
   names one of its headings (GitHub's slugs).

Prints what it checked; exits 1 with a line per problem:
"file:line: option --x not in `ase-client sub --help`".
"""

import pathlib
import re
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[2]
PROGRAMS = {"ase-client", "asered"}
CODE_LANGUAGES = {"", "sh", "bash", "shell", "console", "ini", "text"}
# Options the documentation misspells on purpose, to show the answer.
DELIBERATE = {"--ordr"}

OPTION = re.compile(r"^(--[A-Za-z][\w-]*|-[A-Za-z])(?:=.*)?$")
HELP_OPTION = re.compile(r"(?<![\w-])(--[A-Za-z][\w-]*|-[A-Za-z])(?![\w])")
ENV_ASSIGNMENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*=(.*)$")
PLACEHOLDER = re.compile(r"^[A-Z][A-Z0-9_.-]*$|^\.\.\.$")
FENCE = re.compile(r"^(\s*)(```+|~~~+)\s*([\w+-]*)")


def run_help(*argv):
    out = subprocess.run(list(argv) + ["--help"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                         universal_newlines=True, timeout=60)
    if out.returncode != 0:
        sys.exit(f"FAIL: {' '.join(argv)} --help exited {out.returncode}:\n{out.stdout}")
    return out.stdout


class Helps:
    def __init__(self, client, server):
        self.client, self.server = client, server
        text = run_help(client)
        self.global_text = text
        self.global_opts = set(HELP_OPTION.findall(text.split("Subcommands:")[0]))
        # A global option takes a value when its help line names a type (INT, TEXT, FLOAT...).
        self.global_valued = set(re.findall(r"^\s+(?:-\w,)?(--[\w-]+)\s+[A-Z]+\b", text, re.M))
        subs = text.split("Subcommands:", 1)[1] if "Subcommands:" in text else ""
        self.subcommands = {}
        for m in re.finditer(r"^  ([a-z][\w-]*)\s", subs, re.M):
            self.subcommands[m.group(1)] = None
        if not self.subcommands:
            sys.exit(f"FAIL: no subcommands found in `{client} --help`:\n{text}")
        self.server_opts = set(HELP_OPTION.findall(run_help(server)))

    def sub_opts(self, sub):
        if self.subcommands[sub] is None:
            self.subcommands[sub] = set(HELP_OPTION.findall(run_help(self.client, sub)))
        return self.subcommands[sub]


def clean(token):
    return token.strip("[](){}<>,;:'\"`").rstrip(".")


def program_of(token):
    """The program a command word names (build/ase-client -> ase-client), or None."""
    m = ENV_ASSIGNMENT.match(token)
    if m:
        token = m.group(1)
    name = token.rsplit("/", 1)[-1]
    return name if name in PROGRAMS else None


class Entry:
    """One command shown: its program, subcommands, options with line numbers."""

    def __init__(self, path, line, program, subs=(), unknown=None):
        self.path, self.line, self.program = path, line, program
        self.subs = list(subs)
        self.unknown = unknown  # a first word that is no subcommand (and no placeholder)
        self.options = []  # (line, option)


def parse_client_words(entry, words, line, helps, find_sub):
    """Adds the options of `words` to entry; with find_sub, the first
    non-option word (after global options and their values) is the subcommand."""
    skip = False
    after_bar = False
    for raw in words:
        if raw == "|":
            after_bar = True
            continue
        word = clean(raw)
        if skip:
            skip = False
            after_bar = False
            continue
        m = OPTION.match(word)
        if m:
            entry.options.append((line, m.group(1)))
            if find_sub and m.group(1) in helps.global_valued and "=" not in word:
                skip = True
            after_bar = False
            continue
        if find_sub:
            find_sub = False
            names = [n for n in word.split("|") if n]
            if names and all(n in helps.subcommands for n in names):
                entry.subs.extend(names)
            elif not PLACEHOLDER.match(word) and word:
                entry.unknown = word
        elif after_bar and word in helps.subcommands:
            entry.subs.append(word)
        after_bar = False


def command_segments(text, subcommands):
    """Shell segments of a line: split at &&, ||, ; and at pipes into other
    programs (a `|` followed by an option, a bracket or a subcommand of
    ase-client is an alternative of a synopsis and stays)."""
    text = re.sub(r"(^|\s)#.*$", "", text)  # comment
    segments = []
    for part in re.split(r"\s*(?:&&|\|\||;)\s*", text):
        pieces = re.split(r"\s\|\s", part)
        current = pieces[0]
        for piece in pieces[1:]:
            first = piece.split()[0] if piece.split() else ""
            if first.startswith(("-", "[", "(")) or first in subcommands:
                current += " | " + piece
            else:
                segments.append(current)
                current = piece
        segments.append(current)
    return segments


def start_entry(path, line, segment, helps):
    """An Entry when the segment runs ase-client or asered, else None."""
    words = segment.split()
    while words and (words[0] in ("$", "(", "sudo", "exec", "time") or words[0].startswith("(")):
        if words[0].startswith("(") and len(words[0]) > 1:
            words[0] = words[0][1:]
            continue
        words.pop(0)
    while words and ENV_ASSIGNMENT.match(words[0]) and not program_of(words[0]):
        words.pop(0)
    if not words:
        return None
    program = program_of(words[0])
    if not program:
        return None
    entry = Entry(path, line, program)
    if program == "ase-client":
        parse_client_words(entry, words[1:], line, helps, find_sub=True)
    else:
        for w in words[1:]:
            m = OPTION.match(clean(w))
            if m:
                entry.options.append((line, m.group(1)))
    return entry


def extract(path, helps):
    """The entries of one Markdown file's code blocks and inline code."""
    rel = path.relative_to(ROOT)
    entries = []
    lines = path.read_text(encoding="utf-8").split("\n")
    in_block, lang, fence_indent, fence = False, "", 0, ""
    current = None  # the entry indented synopsis lines continue
    pending = ""   # a line ending in a backslash
    pending_line = 0
    paragraph = []  # the prose lines since the last blank line: (number, text)
    for number, raw in enumerate(lines, 1):
        m = FENCE.match(raw)
        if m and (not in_block or m.group(2)[0] == fence[0] and len(m.group(2)) >= len(fence) and not m.group(3)):
            if not in_block:
                entries.extend(inline_entries(rel, paragraph, helps))
                paragraph = []
                in_block, lang, fence_indent, fence = True, m.group(3).lower(), len(m.group(1)), m.group(2)
            else:
                in_block, current, pending = False, None, ""
            continue
        if not in_block:
            if raw.strip():
                paragraph.append((number, raw))
            else:
                entries.extend(inline_entries(rel, paragraph, helps))
                paragraph = []
            continue
        if lang not in CODE_LANGUAGES:
            continue
        text = raw[fence_indent:] if raw[:fence_indent].strip() == "" else raw.lstrip()
        if pending:
            text, line = pending + " " + text.strip(), pending_line
        else:
            line = number
        if text.rstrip().endswith("\\"):
            pending, pending_line = text.rstrip()[:-1], line
            continue
        pending = ""
        indent = len(text) - len(text.lstrip())
        started = []
        for segment in command_segments(text.strip(), helps.subcommands):
            e = start_entry(rel, line, segment, helps)
            if e:
                started.append(e)
        if started:
            entries.extend(started)
            current = started[-1] if lang == "" else None
            continue
        if current is None or indent == 0 or not text.strip():
            current = None if indent == 0 else current
            continue
        words = re.sub(r"\s#.*$", "", text).split()
        if current.program == "ase-client" and indent <= 4:
            # A synopsis entry of its own: `sub ...`, `sub1|sub2 ...`, `--detach COMMAND ...`.
            e = Entry(rel, line, "ase-client")
            parse_client_words(e, words, line, helps, find_sub=True)
            entries.append(e)
            current = e
        elif current.program == "ase-client":
            parse_client_words(current, words, line, helps, find_sub=False)
        else:
            for w in words:
                m2 = OPTION.match(clean(w))
                if m2:
                    current.options.append((line, m2.group(1)))
    entries.extend(inline_entries(rel, paragraph, helps))
    return entries


def inline_entries(rel, paragraph, helps):
    """Inline `code` of a paragraph that starts with one of the programs (a
    span may run over lines; it counts at the line where it starts)."""
    found = []
    text = "\n".join(raw for _, raw in paragraph)
    starts = []
    offset = 0
    for number, raw in paragraph:
        starts.append((offset, number))
        offset += len(raw) + 1
    for m in re.finditer(r"`([^`]+)`", text):
        words = m.group(1).split()
        if len(words) < 2 or words[0].rsplit("/", 1)[-1] not in PROGRAMS:
            continue  # not a command, or the program's name alone
        number = max(n for o, n in starts if o <= m.start())
        for segment in command_segments(" ".join(words), helps.subcommands):
            e = start_entry(rel, number, segment, helps)
            if e:
                found.append(e)
    return found


def check_commands(files, helps):
    problems = []
    commands = options = 0
    distinct = set()
    for path in files:
        for e in extract(path, helps):
            commands += 1
            where = f"{e.path}:{e.line}"
            if e.unknown:
                problems.append(f"{where}: `{e.unknown}` is not an ase-client subcommand "
                                f"(`ase-client --help` lists {', '.join(sorted(helps.subcommands))})")
            for line, opt in e.options:
                if opt in ("--help", "-h"):
                    continue
                options += 1
                distinct.add((e.program, tuple(e.subs), opt))
                if e.program == "asered":
                    if opt not in helps.server_opts:
                        problems.append(f"{e.path}:{line}: option {opt} not in `asered --help`")
                    continue
                if opt in helps.global_opts or opt in DELIBERATE:
                    continue
                if any(opt in helps.sub_opts(s) for s in e.subs):
                    continue
                shown = " or ".join(f"`ase-client {s} --help`" for s in e.subs) or "`ase-client --help`"
                problems.append(f"{e.path}:{line}: option {opt} not in {shown}")
    return commands, options, len(distinct), problems


def slug(heading):
    text = re.sub(r"[`*_]|\[([^\]]*)\]\([^)]*\)", lambda m: m.group(1) or "", heading.strip().lower())
    return re.sub(r"[^\w\- ]", "", text).replace(" ", "-")


def anchors(path):
    seen, out = {}, set()
    in_block = False
    for raw in path.read_text(encoding="utf-8").split("\n"):
        if FENCE.match(raw):
            in_block = not in_block
            continue
        m = re.match(r"^#{1,6}\s+(.*?)\s*#*\s*$", raw)
        if m and not in_block:
            s = slug(m.group(1))
            n = seen.get(s, 0)
            seen[s] = n + 1
            out.add(s if n == 0 else f"{s}-{n}")
    return out


def check_links(files):
    problems = []
    links = 0
    for path in files:
        rel = path.relative_to(ROOT)
        in_block = False
        for number, raw in enumerate(path.read_text(encoding="utf-8").split("\n"), 1):
            if FENCE.match(raw):
                in_block = not in_block
                continue
            if in_block:
                continue
            text = re.sub(r"`[^`]*`", "", raw)
            for target in re.findall(r"\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)", text):
                if re.match(r"^[a-z][a-z0-9+.-]*:", target):  # http:, https:, mailto:
                    continue
                links += 1
                file_part, _, anchor = target.partition("#")
                dest = (path.parent / file_part).resolve() if file_part else path
                if not dest.exists():
                    problems.append(f"{rel}:{number}: link ({target}): {file_part} does not exist")
                    continue
                if anchor and dest.suffix == ".md" and anchor not in anchors(dest):
                    problems.append(f"{rel}:{number}: link ({target}): no heading #{anchor} in "
                                    f"{dest.relative_to(ROOT) if ROOT in dest.parents else dest}")
    return links, problems


def main():
    if len(sys.argv) != 3:
        sys.exit("usage: docs_commands_test.py ASE_CLIENT ASERED")
    helps = Helps(sys.argv[1], sys.argv[2])
    files = [ROOT / "README.md"] + sorted((ROOT / "docs").glob("*.md"))
    commands, options, distinct, problems = check_commands(files, helps)
    links, link_problems = check_links(files)
    print(f"docs_commands: {len(files)} files; {commands} commands, {options} options checked "
          f"({distinct} distinct program/subcommand/option triples); {links} relative links checked")
    if commands == 0 or options == 0:
        problems.append("no command found: the extractor is broken")
    problems += link_problems
    for p in problems:
        print(p)
    if problems:
        print(f"FAIL: {len(problems)} problem(s)")
        return 1
    print("OK")
    return 0


if __name__ == "__main__":
    sys.exit(main())
