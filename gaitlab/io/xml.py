"""The one way gaitlab parses XML: defusedxml, a size limit, and every parser error as an InputError.

Every XML reader (:mod:`gaitlab.io.mvnx`, :mod:`gaitlab.io.osim`, the ExternalLoads and body-mass
readers of :mod:`gaitlab.io.opensim`) calls :func:`parse_xml`, so the safety rules and the error
mapping live in one place:

* the file must exist, be a regular file and hold 1 to ``max_bytes`` bytes (checked before parsing);
* :mod:`defusedxml` parses it with DTDs, entity declarations and external references **forbidden**:
  a billion-laughs or external-entity file is refused before anything is expanded or fetched.  None
  of the formats read here uses a DTD;
* the raw bytes go to the parser, so the encoding named in the XML declaration (or a BOM) is honoured
  as the XML specification requires; without either the document is UTF-8;
* every way the parser can fail becomes an :class:`gaitlab.errors.InputError` naming the file:
  malformed XML (``ParseError``, with line and column), an unknown encoding in the declaration
  (``LookupError`` from expat), a multi-byte encoding expat does not support or undecodable bytes
  (``ValueError`` / ``UnicodeError``), forbidden constructs, and I/O errors.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from pathlib import Path

import defusedxml
import defusedxml.ElementTree as DET

from gaitlab.errors import InputError


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())[:200]


def parse_xml(path: str | os.PathLike, *, max_bytes: int, expected: str) -> ET.Element:
    """Parse an XML file safely and return its root element.

    Parameters
    ----------
    path
        The XML file.
    max_bytes
        Largest file accepted (bytes); larger files are refused before parsing.
    expected
        What the file should be, for the error messages (e.g. ``"an OpenSim .osim model"``).

    Returns
    -------
    xml.etree.ElementTree.Element
        The document's root element (the tree is built by the standard library's ``TreeBuilder``).

    Raises
    ------
    InputError
        Missing / not a regular file / empty / larger than ``max_bytes`` (``field="size"``), a DTD
        (``field="DOCTYPE"``), an entity declaration or external reference (``field="ENTITY"``), an
        unknown or unsupported encoding (``field="encoding"``), malformed XML, or an I/O error.
    """
    p = Path(path)
    if not p.exists():
        raise InputError(p, f"no such file; expected {expected}")
    if not p.is_file():
        raise InputError(p, f"not a regular file; expected {expected}")
    size = p.stat().st_size
    if size == 0:
        raise InputError(p, f"empty file (file size 0 B); expected {expected}", field="size")
    if size > max_bytes:
        raise InputError(p, f"file is {size} bytes; the limit is {max_bytes} bytes for {expected}", field="size")
    try:
        return DET.parse(str(p), forbid_dtd=True, forbid_entities=True, forbid_external=True).getroot()
    except defusedxml.DTDForbidden:
        raise InputError(p, "forbidden XML construct: a DTD (<!DOCTYPE>; refused because entity definitions "
                         f"allow expansion attacks); expected {expected} as plain XML", field="DOCTYPE") from None
    except (defusedxml.EntitiesForbidden, defusedxml.ExternalReferenceForbidden):
        raise InputError(p, "forbidden XML construct: an entity declaration or external reference; expected "
                         f"{expected} as plain XML", field="ENTITY") from None
    except defusedxml.DefusedXmlException as exc:
        raise InputError(p, f"forbidden XML construct ({type(exc).__name__}); expected {expected} as plain XML") \
            from None
    except ET.ParseError as exc:
        raise InputError(p, f"malformed XML ({_one_line(exc)}); expected {expected}") from None
    except LookupError as exc:  # expat: the declaration names an encoding Python does not know
        raise InputError(p, f"{_one_line(exc)} in the XML declaration; expected UTF-8 (or another standard "
                         f"encoding) for {expected}", field="encoding") from None
    except ValueError as exc:  # expat: multi-byte encodings it cannot handle; UnicodeError is a ValueError
        raise InputError(p, f"cannot decode the file ({_one_line(exc)}); expected UTF-8 XML for {expected}",
                         field="encoding") from None
    except OSError as exc:
        raise InputError(p, f"cannot read the file ({type(exc).__name__}: {_one_line(exc)}); expected {expected}") \
            from None
