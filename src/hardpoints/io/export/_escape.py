"""Free text (names, ``source``, load-case labels) as printable ASCII, for the text exports.

A name read from a result or a mechanism file may hold anything: a line break, a NUL, a
quote, a Unicode line separator (U+2028, U+0085). Written raw into a comment or a string of an
export, a line break ends the comment and what follows is read as the file's own content (a
forged hardpoint row, a ``[BLOCK]``, a YAML key). :func:`escape_ascii` makes such text harmless
by construction: its output is printable ASCII only (``" "`` to ``"~"``), so it holds no line
break of any kind, and it never holds the characters the caller names (the format's quote).
Every other character is *shown*, not obeyed, as a backslash escape (``\\n``, ``\\x00``,
``\\u2028``); a backslash is doubled, so the escape can be undone (the rules of a YAML
double-quoted scalar and of a Python string literal; the TeimOrbit and YAML writers use it).
"""

from __future__ import annotations

__all__ = ["escape_ascii"]

_SHORT = {"\\": "\\\\", "\n": "\\n", "\r": "\\r", "\t": "\\t"}


def escape_ascii(text: str, quote: str = "") -> str:
    """``text`` with every character but printable ASCII (and but ``quote``) as a backslash escape.

    Parameters
    ----------
    text : str
    quote : str
        Characters to escape although printable (the format's string delimiter, ``'`` or ``"``).

    Returns
    -------
    str
        Printable ASCII without the characters of ``quote``: ``\\\\``, ``\\n``, ``\\r``, ``\\t``,
        then ``\\xNN``, ``\\uNNNN`` or ``\\UNNNNNNNN`` (lower-case hex) for the rest.
    """
    text = str(text)
    if text.isascii() and text.isprintable() and "\\" not in text and not any(q in text for q in quote):
        return text
    return "".join(_escaped(ch, quote) for ch in text)


def _escaped(ch: str, quote: str) -> str:
    if ch in _SHORT:
        return _SHORT[ch]
    if " " <= ch <= "~" and ch not in quote:
        return ch
    code = ord(ch)
    if code < 0x100:
        return f"\\x{code:02x}"
    return f"\\u{code:04x}" if code < 0x10000 else f"\\U{code:08x}"
