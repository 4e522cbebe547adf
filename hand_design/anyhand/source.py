"""URDF text for :mod:`hand_design.anyhand`: read a URDF from a string or a file, and parse its ``<robot>`` element.

A ``str`` argument is taken as URDF text and a path object as a file to read;
the parse only checks that the text is well-formed XML with a ``<robot>`` root.
Validation by yourdfpy and Pinocchio happens later, in :class:`~hand_design.anyhand.URDFHand`.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from pathlib import Path

from ..exceptions import URDFFileError, URDFParseError


def read_urdf(source: str | os.PathLike[str]) -> str:
    """Return URDF text: ``source`` itself if it is a ``str``, the file's text if it is a path.

    Raises:
        URDFFileError: The file cannot be read or is not UTF-8.

    """
    if isinstance(source, str):
        return source
    try:
        return Path(source).read_text(encoding="utf-8")
    except OSError as exc:
        raise URDFFileError(source, exc.strerror or str(exc)) from exc
    except UnicodeDecodeError as exc:
        raise URDFFileError(source, f"not UTF-8 text ({exc.reason} at byte {exc.start})") from exc


def parse_urdf_xml(text: str) -> ET.Element:
    """Parse URDF text and return its ``<robot>`` element.

    Raises:
        URDFParseError: The text is not well-formed XML, or its root is not ``<robot>``.

    """
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise URDFParseError(f"the URDF is not well-formed XML: {exc}") from None
    if root.tag != "robot":
        raise URDFParseError(f"the URDF's root element is <{root.tag}>, not <robot>")
    return root
