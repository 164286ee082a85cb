"""msg_docs/ states what hop_ros.interfaces defines: every topic's type and QoS, page and table."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from hop_ros import interfaces

DOCS = Path(__file__).resolve().parents[1] / 'msg_docs'


def qos_words(qos: interfaces.Qos) -> tuple[str, str, int]:
    return ('reliable' if qos.reliable else 'best effort',
            'transient local' if qos.transient_local else 'volatile', qos.depth)


def parse_qos(text: str) -> tuple[str, str, int]:
    reliability = 'best effort' if 'best effort' in text else 'reliable'
    durability = 'transient local' if 'transient local' in text else 'volatile'
    return reliability, durability, int(re.search(r'depth (\d[\d,]*)', text)[1].replace(',', ''))


def pages() -> dict[str, tuple[str, list[str]]]:
    """topic -> (type from the title, QoS lines) of every topic page."""
    out = {}
    for page in sorted(DOCS.glob('*.md')):
        text = page.read_text(encoding='utf-8')
        for title in re.finditer(r'^#{1,2} `([^`]+)` — (\S+)', text, flags=re.M):
            topic, kind = title[1], title[2]
            section = text[title.end():].split('\n#', 1)[0]
            out[topic] = (kind, re.findall(r'^- QoS: (.*)$', section, flags=re.M))
    return out


@pytest.mark.parametrize('topic', sorted(interfaces.TOPIC_QOS))
def test_every_topic_has_a_page_with_its_type_and_qos(topic):
    documented = pages()
    assert topic in documented, f'no msg_docs page for {topic}'
    kind, qos_lines = documented[topic]
    assert kind == interfaces.TOPIC_TYPES[topic]
    assert len(qos_lines) == 1 and parse_qos(qos_lines[0]) == qos_words(
        interfaces.TOPIC_QOS[topic]), (topic, qos_lines)


def test_the_overview_table_agrees_with_the_pages():
    rows = re.findall(r'^\| \[`([^`]+)`\]\([^)]+\) \| ([^|]+) \|[^|]+\|[^|]+\| ([^|]*) \|$',
                      (DOCS / 'README.md').read_text(encoding='utf-8'), flags=re.M)
    table = {topic: qos for topic, _kind, qos in rows}
    for topic, qos in interfaces.TOPIC_QOS.items():
        if topic == interfaces.CONTROLLER_COMMAND_TOPIC:
            continue   # a form of muscle/force (its page), not a row of its own
        assert topic in table, topic
        assert parse_qos(table[topic]) == qos_words(qos), topic
