"""commit-msg hook: the subject line is at most 72 characters and the second line is blank.

Usage (pre-commit passes the message file): ``python .ci/commit_msg.py .git/COMMIT_EDITMSG``.
Exits 1 with the reason when the message breaks the rule (CONTRIBUTING.md, "Commits").
"""

import sys
from pathlib import Path

#: Longest subject line, in characters.
MAX_SUBJECT = 72


def problems(message: str) -> list[str]:
    """What is wrong with a commit message (empty when it follows the rule)."""
    lines = [ln for ln in message.splitlines() if not ln.startswith("#")]
    if not lines or not lines[0].strip():
        return ["the subject line is empty"]
    out = []
    if len(lines[0]) > MAX_SUBJECT:
        out.append(f"the subject line has {len(lines[0])} characters (at most {MAX_SUBJECT})")
    if len(lines) > 1 and lines[1].strip():
        out.append("the second line must be blank (subject, blank line, body)")
    return out


def main(argv: list[str]) -> int:
    """Check the message file named by ``argv[1]``."""
    found = problems(Path(argv[1]).read_text(encoding="utf-8"))
    for p in found:
        print(f"commit message: {p}", file=sys.stderr)
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
