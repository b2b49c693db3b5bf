"""Names in the MJCF and URDF files (round three, item 15): a name that no XML document can hold (NUL,
a lone surrogate, U+FFFE) or that an XML parser rewrites (other control characters) is refused in one
line; any other name is written so that a conforming parser reads it back unchanged.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from xml.dom import minidom

import numpy as np
import pytest
from hostile_support import MODEL3

import prbcas
from prbcas.io.robot_xml import xml_text
from prbcas.spatial.chain import SpatialPRBModel

SPATIAL = SpatialPRBModel([10.0, 20.0], np.full((2, 3), 5.0), np.zeros((2, 3)))
WRITERS = [(prbcas.to_mjcf, "model"), (prbcas.to_urdf, "name")]
MODELS = [MODEL3, SPATIAL]
BAD = {"NUL": "a\x00b", "lone surrogate": "a\ud800b", "escape": "a\x1bb", "tab": "a\tb", "newline": "a\nb",
       "DEL": "a\x7fb", "C1 control": "a\x85b", "U+FFFE": "a\ufffeb", "U+FFFF": "a\uffffb"}


@pytest.mark.parametrize("name", list(BAD.values()), ids=list(BAD))
@pytest.mark.parametrize("model", MODELS, ids=["planar", "spatial"])
@pytest.mark.parametrize("writer", [w for w, _ in WRITERS], ids=["mjcf", "urdf"])
def test_names_no_xml_can_hold_are_refused_in_one_line(writer, model, name):
    with pytest.raises(ValueError) as info:
        writer(model, name=name)
    message = str(info.value)
    assert "\n" not in message and "must not contain control characters" in message, message


@pytest.mark.parametrize("name", ["robot ü 机器人 🤖", "a<b&\"c'>", "x" * 300], ids=["unicode", "markup", "long"])
@pytest.mark.parametrize("model", MODELS, ids=["planar", "spatial"])
@pytest.mark.parametrize("writer, attribute", WRITERS, ids=["mjcf", "urdf"])
def test_other_names_are_well_formed_and_read_back(writer, attribute, model, name):
    text = writer(model, name=name)
    root = minidom.parseString(text.encode("utf-8")).documentElement  # an independent, conforming parser
    assert root.getAttribute(attribute) == name


def test_the_document_writer_refuses_any_text_no_xml_can_hold():
    root = ET.Element("mujoco", model="ok")
    ET.SubElement(root, "text", data="bad \x00 data")
    with pytest.raises(ValueError, match="U\\+0000"):
        xml_text(root)
