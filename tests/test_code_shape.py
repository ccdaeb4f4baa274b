"""The shape of the code in ``src/invphys``: no overlong functions, no repeated blocks.

Two checks, both over every module under ``src/invphys``:

* no function or method holds more than ``MAX_CODE_LINES`` lines of code (blank lines,
  comment-only lines and the docstring do not count) unless its docstring says why, in a
  sentence that starts with ``Length:``;
* pylint's duplicate-code check (R0801) finds no block of ``MIN_SIMILARITY_LINES`` or more
  lines repeated between modules (imports ignored).
"""

from __future__ import annotations

import ast
import io
import re
import subprocess
import sys
import tokenize
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[1]
PACKAGE_DIR = REPO_ROOT / "src" / "invphys"
MAX_CODE_LINES = 150
MIN_SIMILARITY_LINES = 6
_LENGTH_REASON = re.compile(r"(?:^|[.!?]\s+|\n\s*)Length:\s*\S")


def _source_files() -> list[Path]:
    return sorted(PACKAGE_DIR.rglob("*.py"))


def _code_lines(source: str) -> set[int]:
    """The line numbers that hold code: a token other than a comment, newline or indent."""
    skip = {
        tokenize.COMMENT,
        tokenize.NL,
        tokenize.NEWLINE,
        tokenize.INDENT,
        tokenize.DEDENT,
        tokenize.ENCODING,
        tokenize.ENDMARKER,
    }
    lines: set[int] = set()
    for tok in tokenize.generate_tokens(io.StringIO(source).readline):
        if tok.type in skip:
            continue
        lines.update(range(tok.start[0], tok.end[0] + 1))
    return lines


def _docstring_lines(node: ast.FunctionDef | ast.AsyncFunctionDef) -> set[int]:
    body = node.body
    if (
        body
        and isinstance(body[0], ast.Expr)
        and isinstance(body[0].value, ast.Constant)
        and isinstance(body[0].value.value, str)
    ):
        first = body[0]
        return set(range(first.lineno, (first.end_lineno or first.lineno) + 1))
    return set()


def function_lengths(path: Path) -> list[tuple[int, str, int, str]]:
    """``(line, qualified name, code lines, docstring)`` for each function in ``path``.

    A function's lines run from its ``def`` (decorators included) to its last line; nested
    functions count in the function that holds them and also on their own.
    """
    source = path.read_text(encoding="utf-8")
    tree = ast.parse(source, filename=str(path))
    code = _code_lines(source)
    found: list[tuple[int, str, int, str]] = []

    def visit(node: ast.AST, prefix: str) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef):
                name = f"{prefix}{child.name}"
                start = min([child.lineno, *(d.lineno for d in child.decorator_list)])
                span = set(range(start, (child.end_lineno or child.lineno) + 1))
                n = len((span & code) - _docstring_lines(child))
                found.append((child.lineno, name, n, ast.get_docstring(child) or ""))
                visit(child, f"{name}.")
            elif isinstance(child, ast.ClassDef):
                visit(child, f"{prefix}{child.name}.")
            else:
                visit(child, prefix)

    visit(tree, "")
    return found


def test_no_function_over_the_line_limit_without_a_reason():
    offenders = []
    for path in _source_files():
        for line, name, n, doc in function_lengths(path):
            if n > MAX_CODE_LINES and not _LENGTH_REASON.search(doc):
                rel = path.relative_to(REPO_ROOT)
                offenders.append(f"{rel}:{line} {name} {n} lines")
    assert not offenders, (
        f"functions over {MAX_CODE_LINES} lines of code with no 'Length:' reason in their "
        "docstring:\n" + "\n".join(offenders)
    )


def test_code_line_count_skips_blanks_comments_and_the_docstring(tmp_path):
    path = tmp_path / "m.py"
    path.write_text(
        "def f(x):\n"
        '    """Doc.\n'
        "\n"
        '    More doc."""\n'
        "    # a comment\n"
        "\n"
        "    y = (x +\n"
        "         1)  # trailing comment\n"
        "    s = '''a\n"
        "\n"
        "b'''\n"
        "    return y\n"
        "\n"
        "class C:\n"
        "    @staticmethod\n"
        "    def g():\n"
        "        pass\n",
        encoding="utf-8",
    )
    lengths = {name: n for _, name, n, _ in function_lengths(path)}
    # def, the two lines of y, the three of s (the blank inside the string is code), return
    assert lengths == {"f": 7, "C.g": 3}


def test_no_repeated_blocks():
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "pylint",
            "--disable=all",
            "--enable=duplicate-code",
            f"--min-similarity-lines={MIN_SIMILARITY_LINES}",
            "--ignore-imports=y",
            "--score=n",
            str(PACKAGE_DIR),
        ],
        capture_output=True,
        text=True,
        cwd=REPO_ROOT,
    )
    report = proc.stdout + proc.stderr
    assert "R0801" not in report, f"pylint found repeated code:\n{report}"
    # pylint's exit status is a bit mask of message kinds; anything from 32 up is a usage
    # error or a crash, which would otherwise pass as "no duplicates".
    assert proc.returncode < 32 and not proc.stderr.strip(), report
