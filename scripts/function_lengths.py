#!/usr/bin/env python3
"""Lists every C++ function definition under src/ and solvers/ with its length in lines.

    python3 scripts/function_lengths.py [ROOT] [--over N] [--top K] [--dirs src,solvers]

ROOT is the source tree (default: the repository this script is in). Every .cpp/.hpp/.h/.cc file
under ROOT/<dir> is read; the functions are printed longest first, one a line:

    LINES  FILE:LINE  NAME        (and "  > N" when LINES exceeds --over, default 150)

followed by the number of functions over the threshold. A function's length runs from the first
line of its definition (template prefix and return type included) to its closing brace,
inclusive. The exit status is 0 whatever the lengths (a report, not a check).

How definitions are found: comments, string and character literals (raw strings included;
digit separators such as 20'000'000 are kept as numbers) and preprocessor lines are blanked out,
then the braces are matched scope by scope. A brace block at namespace or class scope is
  - a namespace or `extern "C"` block: its contents are scanned (the block is not a function);
  - a class, struct or union body: scanned, so member functions defined in it count
    (named Class::member);
  - an enum body or a brace initialiser: skipped;
  - a function body when the statement before it ends with a parameter list followed only by
    qualifiers (const, noexcept, override, final, &, &&, a trailing return type, requires, try)
    or by a constructor's member-initialiser list (whose own braces are initialisers, not the body).
Everything inside a function body — lambdas, local classes, nested blocks — belongs to that
function, which is what its length measures.
"""

import argparse
import os
import re
import sys

EXTENSIONS = (".cpp", ".hpp", ".h", ".cc", ".cxx", ".hh")
RAW_PREFIXES = ("R", "u8R", "uR", "UR", "LR")
NOT_FUNCTIONS = {"if", "for", "while", "switch", "catch", "return", "sizeof", "decltype",
                 "alignas", "alignof", "static_assert", "noexcept", "requires", "typeid"}
QUALIFIERS = {"const", "volatile", "noexcept", "override", "final", "&", "&&", "throw",
              "mutable", "constexpr", "try"}
PUNCT3 = ("<=>", "->*", "...", "<<=", ">>=")
PUNCT2 = ("::", "->", "&&", "||", "==", "!=", "<=", ">=", "+=", "-=", "*=", "/=", "%=",
          "&=", "|=", "^=", "++", "--", "<<", ".*", "##")


def blank(text):
    """Returns text with comments, literals and preprocessor lines replaced by spaces (newlines
    kept, so that positions map to the same lines). A string literal becomes "" padded with
    spaces, a character literal 0 padded with spaces."""
    out = list(text)
    n = len(text)
    i = 0
    line_start = True  # only whitespace since the last newline

    def wipe(a, b):
        for k in range(a, b):
            if out[k] != "\n":
                out[k] = " "

    while i < n:
        c = text[i]
        if c == "\n":
            line_start = True
            i += 1
            continue
        if line_start and c == "#":
            # preprocessor directive, with its backslash continuations (and comments inside)
            j = i
            while j < n:
                if text[j] == "\n" and text[j - 1] != "\\":
                    break
                if text.startswith("/*", j):
                    e = text.find("*/", j + 2)
                    j = n if e < 0 else e + 2
                    continue
                j += 1
            wipe(i, j)
            i = j
            continue
        if not c.isspace():
            line_start = False
        if text.startswith("//", i):
            j = text.find("\n", i)
            j = n if j < 0 else j
            wipe(i, j)
            i = j
            continue
        if text.startswith("/*", i):
            j = text.find("*/", i + 2)
            j = n if j < 0 else j + 2
            wipe(i, j)
            i = j
            continue
        if c == '"':
            m = re.search(r"([A-Za-z0-9_]+)$", text[max(0, i - 3):i])
            if m and m.group(1) in RAW_PREFIXES:
                close = text.find("(", i)
                delim = text[i + 1:close]
                end = text.find(")" + delim + '"', close)
                j = n if end < 0 else end + len(delim) + 2
            else:
                j = i + 1
                while j < n and text[j] != '"':
                    j += 2 if text[j] == "\\" else 1
                j = min(j + 1, n)
            wipe(i, j)
            out[i] = '"'
            if j - 1 > i:
                out[j - 1] = '"'
            i = j
            continue
        if c == "'":
            m = re.search(r"([0-9A-Za-z_.']+)$", text[max(0, i - 64):i])
            if m and m.group(1)[0].isdigit():
                i += 1  # digit separator inside a number
                continue
            j = i + 1
            while j < n and text[j] != "'" and text[j] != "\n":
                j += 2 if text[j] == "\\" else 1
            j = min(j + 1, n)
            wipe(i, j)
            out[i] = "0"
            i = j
            continue
        i += 1
    return "".join(out)


IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
NUMBER = re.compile(r"[0-9][0-9A-Za-z_.']*")


def tokenize(text):
    """(token, line) pairs of blanked text; a string literal is the single token STR."""
    tokens = []
    line = 1
    i = 0
    n = len(text)
    while i < n:
        c = text[i]
        if c == "\n":
            line += 1
            i += 1
            continue
        if c.isspace():
            i += 1
            continue
        if c == '"':
            j = text.find('"', i + 1)
            j = n if j < 0 else j + 1
            tokens.append(("STR", line))
            line += text.count("\n", i, j)
            i = j
            continue
        m = IDENT.match(text, i) or NUMBER.match(text, i)
        if m:
            tokens.append((m.group(0), line))
            i = m.end()
            continue
        for p in PUNCT3 + PUNCT2:
            if text.startswith(p, i):
                tokens.append((p, line))
                i += len(p)
                break
        else:
            tokens.append((c, line))
            i += 1
    return tokens


class Scanner:
    def __init__(self, tokens, path):
        self.t = [tok for tok, _ in tokens]
        self.line = [ln for _, ln in tokens]
        self.path = path
        self.functions = []  # (lines, path, line, name)
        self.warnings = []

    def match(self, i, open_, close):
        """Index of the token closing the group opened at i."""
        depth = 0
        for k in range(i, len(self.t)):
            if self.t[k] == open_:
                depth += 1
            elif self.t[k] == close:
                depth -= 1
                if depth == 0:
                    return k
        self.warnings.append(f"{self.path}:{self.line[i]}: unbalanced '{open_}'")
        return len(self.t) - 1

    def skip_angles(self, i):
        """Index after the template argument list opened by '<' at i (counts '>>' as two)."""
        depth = 0
        k = i
        while k < len(self.t):
            tok = self.t[k]
            if tok == "<":
                depth += 1
            elif tok == ">":
                depth -= 1
            elif tok == ">>":
                depth -= 2
            elif tok == "(":
                k = self.match(k, "(", ")")
            elif tok in ("{", ";"):
                return k
            if depth <= 0:
                return k + 1
            k += 1
        return k

    def strip_prefix(self, s, e):
        """First head token after template<...> prefixes and [[attributes]]."""
        while s < e:
            if self.t[s] == "template" and s + 1 < e and self.t[s + 1] == "<":
                s = self.skip_angles(s + 1)
            elif self.t[s] == "[" and s + 1 < e and self.t[s + 1] == "[":
                s = self.match(s, "[", "]") + 1
            else:
                break
        return s

    def top_level_groups(self, s, e):
        """(open, close) of the parenthesised groups at the top level of tokens s..e-1."""
        groups = []
        k = s
        while k < e:
            if self.t[k] == "(":
                c = self.match(k, "(", ")")
                groups.append((k, c))
                k = c + 1
            else:
                k += 1
        return groups

    def trailer_kind(self, k, e):
        """What follows a parameter list that closes at k-1, up to the '{' at e: 'plain' for
        qualifiers only, 'init' when a member-initialiser list starts (returns its ':' index),
        None when it is not a function declarator."""
        while k < e:
            tok = self.t[k]
            if tok in QUALIFIERS:
                k += 1
                if k < e and self.t[k] == "(" and tok in ("noexcept", "throw"):
                    k = self.match(k, "(", ")") + 1
                continue
            if tok == "->" or tok == "requires":
                # a trailing return type or constraint; a ':' at its top level still starts an
                # initialiser list, but trailing return types never carry one in this code
                return ("plain", None)
            if tok == ":":
                return ("init", k)
            return (None, None)
        return ("plain", None)

    def function_name(self, open_paren, s):
        """The declarator's name before the '(' at open_paren (qualified, operators named)."""
        j = open_paren - 1
        for back in range(1, 5):
            if j - back + 1 >= s and self.t[j - back + 1] == "operator":
                start = j - back + 1
                rest = self.t[start + 1:open_paren]
                sep = " " if rest and re.match(r"[A-Za-z_]", rest[0]) else ""
                name = "operator" + sep + " ".join(rest) if sep else "operator" + "".join(rest)
                if name == "operator" and self.t[open_paren] == "(":
                    name = "operator()"
                return self.qualify(start, s, name)
        if j < s:
            return None
        tok = self.t[j]
        if tok == ">":  # explicit specialisation f<T>(...)
            depth = 0
            while j >= s:
                if self.t[j] == ">":
                    depth += 1
                elif self.t[j] == "<":
                    depth -= 1
                    if depth == 0:
                        j -= 1
                        break
                j -= 1
            if j < s:
                return None
            tok = self.t[j]
        if not re.match(r"[A-Za-z_]", tok):
            return None
        name = tok
        if j - 1 >= s and self.t[j - 1] == "~":
            name = "~" + name
            j -= 1
        return self.qualify(j, s, name)

    def qualify(self, j, s, name):
        """Prepends A::B:: qualifiers that precede token j."""
        while j - 2 >= s and self.t[j - 1] == "::":
            k = j - 2
            if self.t[k] == ">":  # Foo<T>::bar
                depth = 0
                while k >= s:
                    if self.t[k] == ">":
                        depth += 1
                    elif self.t[k] == "<":
                        depth -= 1
                        if depth == 0:
                            k -= 1
                            break
                    k -= 1
            if k < s or not re.match(r"[A-Za-z_]", self.t[k]):
                break
            name = self.t[k] + "::" + name
            j = k
        return name

    def initialiser_list_end(self, colon):
        """Index of the body '{' after a member-initialiser list starting at ':'."""
        k = colon + 1
        while k < len(self.t):
            # a member or base name: identifiers, ::, template arguments
            while k < len(self.t) and (re.match(r"[A-Za-z_]", self.t[k]) or self.t[k] == "::"):
                k += 1
                if k < len(self.t) and self.t[k] == "<":
                    k = self.skip_angles(k)
            if k >= len(self.t):
                return None
            if self.t[k] == "(":
                k = self.match(k, "(", ")") + 1
            elif self.t[k] == "{":
                k = self.match(k, "{", "}") + 1
            else:
                return None
            if k < len(self.t) and self.t[k] == "...":
                k += 1
            if k < len(self.t) and self.t[k] == ",":
                k += 1
                continue
            if k < len(self.t) and self.t[k] == "{":
                return k
            return None
        return None

    def classify(self, s, i):
        """At a '{' (index i) at namespace/class scope, with the statement starting at s:
        ('scope', name) to scan inside, ('function', name, body_open) or ('skip',)."""
        h = self.strip_prefix(s, i)
        head = self.t[h:i]
        if not head:
            return ("skip",)
        if head[0] == "namespace" or head[:2] == ["inline", "namespace"]:
            return ("scope", None)
        if head[0] == "extern" and len(head) >= 2 and head[1] == "STR":
            return ("scope", None)
        k0 = 1 if head[0] in ("typedef", "friend") and len(head) > 1 else 0
        if head[k0] in ("class", "struct", "union"):
            # a class body, unless the head is a function returning an elaborated type
            fn = self.function_at(h, i)
            if fn is not None:
                return fn
            name = None
            for tok in head[k0 + 1:]:
                if tok in (":", "{"):
                    break
                if re.match(r"[A-Za-z_]", tok) and tok not in ("alignas", "final"):
                    name = tok
            return ("scope", name)
        if head[0] == "enum":
            return ("skip",)
        # '=' at the top level before any parameter list: an initialiser (a lambda included)
        depth = 0
        for k in range(h, i):
            tok = self.t[k]
            if tok in ("(", "["):
                depth += 1
            elif tok in (")", "]"):
                depth -= 1
            elif tok == "=" and depth == 0 and self.t[k - 1] != "operator":
                return ("skip",)
        return self.function_at(h, i) or ("skip",)

    def function_at(self, h, i):
        """('function', name, body_open) when tokens h..i-1 end with a function declarator."""
        for open_, close in self.top_level_groups(h, i):
            kind, colon = self.trailer_kind(close + 1, i)
            if kind is None:
                continue
            name = self.function_name(open_, h)
            if name is None or name in NOT_FUNCTIONS:
                return None
            body = i
            if kind == "init":
                body = self.initialiser_list_end(colon)
                if body is None:
                    return None
            return ("function", name, body)
        return None

    def scan(self, i, class_name=None):
        """Scans a namespace/class scope from token i to its closing '}' (returned index)."""
        s = i
        while i < len(self.t):
            tok = self.t[i]
            if tok == ";":
                s = i + 1
            elif tok == "}":
                return i
            elif tok == ":" and i > 0 and self.t[i - 1] in ("public", "private", "protected"):
                s = i + 1
            elif tok == "(":
                i = self.match(i, "(", ")")
            elif tok == "{":
                kind = self.classify(s, i)
                if kind[0] == "scope":
                    nested = class_name
                    if kind[1]:
                        nested = f"{class_name}::{kind[1]}" if class_name else kind[1]
                    i = self.scan(i + 1, nested)
                    # `struct {...} x;` and `namespace {...}` both continue to the next statement
                    if self.t[s] in ("namespace", "inline", "extern"):
                        s = i + 1
                elif kind[0] == "function":
                    name = kind[1]
                    if class_name and "::" not in name:
                        name = f"{class_name}::{name}"
                    end = self.match(kind[2], "{", "}")
                    first = self.line[s]
                    self.functions.append((self.line[end] - first + 1, self.path, first, name))
                    i = end
                    s = i + 1
                else:
                    i = self.match(i, "{", "}")
                    # a brace initialiser continues its statement (`int a[] = {...};`); a
                    # function-like macro block (`TEST(...) {...}`) has no ';' after it
            i += 1
        return i


def functions_in(path, rel):
    with open(path, encoding="utf-8", errors="replace") as f:
        text = f.read()
    sc = Scanner(tokenize(blank(text)), rel)
    end = sc.scan(0)
    if end < len(sc.t) - 1:
        sc.warnings.append(f"{rel}:{sc.line[end]}: unmatched '}}'")
    return sc.functions, sc.warnings


def main(argv=None):
    here = os.path.dirname(os.path.abspath(__file__))
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("root", nargs="?", default=os.path.dirname(here), help="source tree (default: this repository)")
    ap.add_argument("--over", type=int, default=150, help="flag functions longer than this (default 150)")
    ap.add_argument("--top", type=int, default=0, help="print only the K longest (default: all)")
    ap.add_argument("--dirs", default="src,solvers", help="comma-separated folders under ROOT (default src,solvers)")
    args = ap.parse_args(argv)

    found, warnings = [], []
    for d in args.dirs.split(","):
        base = os.path.join(args.root, d)
        if not os.path.isdir(base):
            warnings.append(f"{base}: no such folder")
            continue
        for dirpath, dirnames, filenames in os.walk(base):
            dirnames.sort()
            for fn in sorted(filenames):
                if fn.endswith(EXTENSIONS):
                    p = os.path.join(dirpath, fn)
                    funcs, warns = functions_in(p, os.path.relpath(p, args.root))
                    found += funcs
                    warnings += warns
    found.sort(key=lambda r: (-r[0], r[1], r[2]))
    shown = found[:args.top] if args.top > 0 else found
    for lines, path, line, name in shown:
        flag = f"  > {args.over}" if lines > args.over else ""
        print(f"{lines:6d}  {path}:{line}  {name}{flag}")
    over = sum(1 for r in found if r[0] > args.over)
    print(f"{len(found)} functions, {over} over {args.over} lines")
    for w in warnings:
        print("warning: " + w, file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
