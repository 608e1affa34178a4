"""gaitlab.io.xml.parse_xml: the single XML entry point (encodings, hostile files, every parser error an
InputError) and the rule that every XML reader goes through it."""

from __future__ import annotations

import ast
import time
from pathlib import Path

import pytest
from test_safety import XML_READERS, _reader  # one list of XML readers for both test files

from gaitlab.errors import InputError
from gaitlab.io.xml import parse_xml

ROOT = Path(__file__).resolve().parent.parent


def _parse(tmp_path: Path, data: bytes, name: str = "a.xml", **kw):
    p = tmp_path / name
    p.write_bytes(data)
    return parse_xml(p, max_bytes=kw.pop("max_bytes", 1 << 20), expected="a test document")


def test_encodings_are_honoured(tmp_path):
    """The raw bytes reach the parser: a Latin-1 declaration, a UTF-16 BOM and a UTF-8 BOM all give the same
    text 'é' (U+00E9); without declaration or BOM the document is UTF-8."""
    doc = '<a n="\u00e9">\u00e9</a>'
    for data in (doc.encode("utf-8"), b"\xef\xbb\xbf" + doc.encode("utf-8"),
                 b'<?xml version="1.0" encoding="ISO-8859-1"?>' + doc.encode("latin-1"),
                 ('<?xml version="1.0" encoding="UTF-16"?>' + doc).encode("utf-16")):
        root = _parse(tmp_path, data)
        assert root.tag == "a" and root.text == "\u00e9" and root.get("n") == "\u00e9"


@pytest.mark.parametrize("data, field, words", [
    (b'<?xml version="1.0" encoding="utfinf"?><a/>', "encoding", "unknown encoding: utfinf"),  # was LookupError
    (b'<?xml version="1.0" encoding="shift_jis"?><a/>', "encoding", "multi-byte"),  # was ValueError
    (b'<?xml version="1.0" encoding="utf-16"?><a/>', None, "malformed XML"),  # declared != actual
    (b"<a><b></a>", None, "malformed XML (mismatched tag: line 1, column"),
    (b"<a>\xff</a>", None, "malformed XML"),
    (b'<!DOCTYPE a><a/>', "DOCTYPE", "forbidden XML construct: a DTD"),
    (b"\x00\x00", None, "malformed XML"),
])
def test_parser_errors_are_input_errors(tmp_path, data, field, words):
    """Every way expat / defusedxml fails -- unknown or unsupported encodings (LookupError / ValueError,
    the fuzz battery's mvnx 8, osim 4045, id_setup 14), malformed XML, undecodable bytes, a DTD -- is one
    InputError line naming the file."""
    with pytest.raises(InputError) as exc:
        _parse(tmp_path, data)
    msg = str(exc.value)
    assert words in msg and str(tmp_path / "a.xml") in msg and "\n" not in msg
    assert exc.value.field == field


def test_file_checks(tmp_path):
    """Missing, a directory, empty, and over the size limit: refused before parsing."""
    with pytest.raises(InputError, match="no such file"):
        parse_xml(tmp_path / "absent.xml", max_bytes=100, expected="x")
    with pytest.raises(InputError, match="not a regular file"):
        parse_xml(tmp_path, max_bytes=100, expected="x")
    with pytest.raises(InputError, match="empty file") as exc:
        _parse(tmp_path, b"")
    assert exc.value.field == "size"
    with pytest.raises(InputError, match="file is 11 bytes; the limit is 10 bytes") as exc:
        _parse(tmp_path, b"<a>123</a>\n", max_bytes=10)
    assert exc.value.field == "size"


def test_entity_bomb_refused_before_expansion(tmp_path):
    """A billion-laughs document (10^9 'lol' if expanded) is refused in well under a second of CPU."""
    ents = '<!ENTITY l0 "lol">' + "".join(f'<!ENTITY l{i} "{f"&l{i - 1};" * 10}">' for i in range(1, 10))
    data = f'<?xml version="1.0"?><!DOCTYPE a [{ents}]><a>&l9;</a>'.encode()
    t0 = time.process_time()
    with pytest.raises(InputError, match="forbidden XML construct"):
        _parse(tmp_path, data)
    assert time.process_time() - t0 < 2.0


@pytest.mark.parametrize("name", sorted(XML_READERS))
@pytest.mark.parametrize("decl", ['encoding="utfinf"', 'encoding="shift_jis"'])
def test_every_reader_maps_encoding_errors(tmp_path, name, decl):
    """Regression for fuzz signatures 1, 3 and 4: each XML reader, given a declaration with an unknown or
    unsupported encoding, raises the entry point's InputError (field 'encoding'), not LookupError /
    ValueError."""
    root, suffix = XML_READERS[name]
    p = tmp_path / f"bad{suffix}"
    p.write_bytes(f'<?xml version="1.0" {decl}?><{root}/>'.encode())
    with pytest.raises(InputError) as exc:
        _reader(name)(p)
    assert exc.value.field == "encoding" and str(p) in str(exc.value)


#: Parsing functions of defusedxml.ElementTree / xml.etree.ElementTree.
PARSERS = {"parse", "fromstring", "fromstringlist", "iterparse", "XML", "XMLParser", "XMLPullParser"}


def xml_parse_calls(source: str) -> list[int]:
    """Line numbers of calls to a parse function of a module imported from defusedxml or xml.etree."""
    tree = ast.parse(source)
    names = set()  # local names bound to those modules or to their parser functions
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names |= {a.asname or a.name.split(".")[0] for a in node.names
                      if a.name.startswith(("defusedxml", "xml.etree"))}
        elif isinstance(node, ast.ImportFrom) and (node.module or "").startswith(("defusedxml", "xml.etree")):
            names |= {a.asname or a.name for a in node.names}
    lines = []
    for node in ast.walk(tree):
        if not isinstance(node, ast.Call):
            continue
        f = node.func
        if isinstance(f, ast.Attribute) and f.attr in PARSERS:
            base = f.value
            while isinstance(base, ast.Attribute):
                base = base.value
            if isinstance(base, ast.Name) and base.id in names:
                lines.append(node.lineno)
        elif isinstance(f, ast.Name) and f.id in PARSERS and f.id in names:
            lines.append(node.lineno)
    return sorted(lines)


def test_xml_parse_call_scanner_known_answers():
    """The scanner finds each parse call of the old readers' styles and ignores building XML / other parses."""
    src = """
import xml.etree.ElementTree as ET
import defusedxml
from defusedxml import ElementTree as DET
from defusedxml.ElementTree import fromstring
root = DET.fromstring(b"<a/>")
tree = defusedxml.ElementTree.parse("f.xml")
r2 = fromstring(b"<a/>")
el = ET.Element("a"); ET.SubElement(el, "b"); ET.tostring(el)
x = json.loads("{}"); y = parser.parse("s")
"""
    assert xml_parse_calls(src) == [6, 7, 8]


def test_only_the_entry_point_calls_an_xml_parser():
    """No module under gaitlab/ but gaitlab/io/xml.py calls an XML parse function, so no reader can bypass
    the size limit, the forbidden DTD / entities and the error mapping.  Building XML is allowed."""
    offenders = [f"{p.relative_to(ROOT)}:{n}" for p in sorted((ROOT / "gaitlab").rglob("*.py"))
                 if p != ROOT / "gaitlab" / "io" / "xml.py" for n in xml_parse_calls(p.read_text(encoding="utf-8"))]
    assert not offenders, f"XML parsed outside gaitlab.io.xml.parse_xml: {offenders}"
    assert xml_parse_calls((ROOT / "gaitlab" / "io" / "xml.py").read_text(encoding="utf-8")), "scanner is blind"
