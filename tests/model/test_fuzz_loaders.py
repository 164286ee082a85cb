"""Fuzzing the pattern and parameter loaders with malformed documents (issue 9).

A seeded generator (no extra dependency) mutates a valid pattern / parameter file: wrong types,
missing and unknown keys, NaN/inf, huge numbers, deep nesting, aliases and alias bombs, tags,
binary bytes, truncation, very long strings, several documents, oversized files. Every document
must be refused with a ModelInputError (what the CLI and the nodes turn into exit status 2)
whose message is one line under 300 characters -- never another exception -- and each load is
bounded in time (a hang fails; the bound is far above what a load takes, not a speed claim).
"""

from __future__ import annotations

import contextlib
import random
import signal
import subprocess
import sys

import pytest

from hop_ros.model.activation import load_pattern
from hop_ros.model.errors import ModelInputError
from hop_ros.model.params import Params, load_params
from hop_ros.paths import pattern_path

DOCUMENTS = 1000          # per loader
MESSAGE_LIMIT = 300       # characters
HANG_LIMIT = 5.0          # [s] per document: a load takes milliseconds, a hang runs forever


class Hang(Exception):
    pass


@contextlib.contextmanager
def time_bound(seconds: float):
    def on_alarm(_signum, _frame):
        raise Hang(f'no answer within {seconds} s')
    previous = signal.signal(signal.SIGALRM, on_alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


# -- the generator -----------------------------------------------------------------------------

PATTERN_KEYS = ('fl', 'fv', 'grid_step', 'activation', 'release_height')
NAN_INF = ('.nan', '.inf', '-.inf', '.NaN', '+.inf')
HUGE = ('1e400', '-1e400', '1' + '0' * 400, '9' * 5000, '1.0e-400', '0x' + 'f' * 300)
WRONG = ("'0.5'", 'true', 'null', '[]', '{}', '[0.5]', '{a: 1}', '2024-01-01', '~', "''",
         '!!binary aGVsbG8=', '"\\x00"', '-', '[[0.5, 1]]', '12:30:00')


class Fuzzer:
    """Malformed variants of a pattern or parameter document, as text or bytes."""

    def __init__(self, seed: int, kind: str) -> None:
        self.rng = random.Random(seed)
        self.kind = kind

    # A valid document, as ordered (key, YAML text of the value) pairs.
    def base(self) -> list[tuple[str, str]]:
        rng = self.rng
        if self.kind == 'pattern':
            genes = ', '.join(str(rng.choice((0.0, 0.25, 0.5, 0.75, 1.0)))
                              for _ in range(rng.randint(2, 40)))
            return [('fl', rng.choice(('hill', 'linear', 'constant'))),
                    ('fv', rng.choice(('hill', 'linear', 'constant'))),
                    ('grid_step', rng.choice(('0.025', '0.01', '0.001', '0.1'))),
                    ('activation', f'[{genes}]'),
                    ('release_height', rng.choice(('1.05', '1.1', '1.5', '1.0')))]
        p = Params()
        names = rng.sample(('m', 'g', 'Fmax', 'Lopt', 'w', 'c', 'vmax', 'K', 'N', 'k', 'mu'),
                           rng.randint(1, 6))
        return [(n, repr(getattr(p, n))) for n in names]

    def bad_value(self) -> str:
        rng = self.rng
        pick = rng.random()
        if pick < 0.2:
            return rng.choice(NAN_INF)
        if pick < 0.4:
            return rng.choice(HUGE)
        if pick < 0.7:
            return rng.choice(WRONG)
        if pick < 0.85:
            return repr('x' * rng.choice((1, 100, 5000, 40_000)))
        return rng.choice(('-1', '0', '0.0', '1e-20', '1e-300', '2.0', '-0.025', '1e9'))

    def render(self, pairs, wrap: bool | None = None) -> str:
        body = ''.join(f'{k}: {v}\n' for k, v in pairs)
        if self.kind == 'params' and (self.rng.random() < 0.5 if wrap is None else wrap):
            body = 'params:\n' + ''.join(f'  {line}\n' for line in body.splitlines())
        return body

    def document(self) -> tuple[str, str | bytes]:
        rng = self.rng
        case = rng.choice(CASES)
        return case, getattr(self, f'_{case}')()

    def _wrong_value(self):
        pairs = self.base()
        i = self.rng.randrange(len(pairs))
        if self.kind == 'params':
            # A value of a float field that is no valid one: bool, text, NaN, <= 0, ...
            # (12:30:00 is sexagesimal 45000 in YAML 1.1: a valid mass)
            value = self.rng.choice(tuple(w for w in WRONG if w != '12:30:00') + NAN_INF
                                    + HUGE[:3] + ('-5.0', '0', 'yes'))
            if pairs[i][0] in ('c', 'vmax'):
                value = value.replace('-5.0', '5.0')
        else:
            value = self.bad_value()
            if pairs[i][0] == 'activation' and self.rng.random() < 0.5:
                genes = pairs[i][1][1:-1].split(', ')
                genes[self.rng.randrange(len(genes))] = self.rng.choice(
                    NAN_INF + ('-0.1', '1.5', "'0.5'", 'null', '[0.5]', 'true', '1e400'))
                value = f'[{", ".join(genes)}]'
        pairs[i] = (pairs[i][0], value)
        return self.render(pairs)

    def _missing_keys(self):
        if self.kind == 'params':   # an empty mapping is valid: drop the keys, add a typo
            return self.render([('Lopt_', '0.9'), ('releas_height', '1.3')])
        pairs = self.base()
        gone = set(self.rng.sample(PATTERN_KEYS, self.rng.randint(1, 5)))
        return self.render([p for p in pairs if p[0] not in gone])

    def _extra_keys(self):
        pairs = self.base()
        if self.kind == 'params':
            pairs.insert(self.rng.randrange(len(pairs) + 1),
                         (self.rng.choice(('l0', 'mass', 'Fmax2', 'x' * 3000, '42', 'null',
                                           'true', '1.5', '2024-01-01')), '1.0'))
            return self.render(pairs)
        # Extra keys are harmless in a pattern; a bad provenance is not.
        pairs.append(('provenance', self.rng.choice(('[1, 2]', '3', "'text'", 'true'))))
        pairs.append(('comment', 'anything'))
        return self.render(pairs)

    def _not_a_mapping(self):
        docs = ('- a\n- b\n', '42\n', "'text'\n", '[1, 2, 3]\n', '.nan\n', 'params: [1, 2]\n',
                'params: 5\n', '!!set {a, b}\n', 'true\n')
        if self.kind == 'pattern':   # an empty parameter file means the defaults
            docs += ('', '# only a comment\n', 'null\n', '---\n')
        return self.rng.choice(docs)

    def _aliases(self):
        """Aliases that make a document malformed: a bomb, a recursive or undefined alias, or
        a value copied by alias into a field of another type (benign aliases are valid)."""
        rng = self.rng
        pairs = self.base()
        pick = rng.random()
        bomb = '[' + ', '.join(f'&{k} [{", ".join([f"*{p}"] * 9 if p else ["lol"] * 9)}]'
                               for k, p in zip('abcdefg', ['', *'abcdef'])) + ']'
        i = rng.randrange(len(pairs))
        if pick < 0.3:
            pairs[i] = (pairs[i][0], bomb)
        elif pick < 0.45:
            pairs[i] = (pairs[i][0], rng.choice(('&r [1.0, *r]', '&r {a: *r}', '&r [[*r]]')))
        elif pick < 0.6:
            pairs[i] = (pairs[i][0], '*undefined')
        elif pick < 0.85:
            # A string (anchored) copied into a number field, or a number into a string field.
            if self.kind == 'params':
                pairs.insert(0, ('fitness_height', '&x apex'))
                pairs.append((rng.choice(('m', 'g', 'Fmax')), '*x'))
            else:
                src, dst = rng.choice((('fl', 'grid_step'), ('fv', 'release_height'),
                                       ('grid_step', 'fl'), ('activation', 'release_height'),
                                       ('release_height', 'activation')))
                keys = [k for k, _ in pairs]
                a, b = keys.index(src), keys.index(dst)
                if a > b:   # the anchor must come first
                    pairs[a], pairs[b] = pairs[b], pairs[a]
                    keys = [k for k, _ in pairs]
                    a, b = keys.index(src), keys.index(dst)
                pairs[a] = (src, f'&x {pairs[a][1]}')
                pairs[b] = (dst, '*x')
        else:
            return self.render(pairs) + f'base: &b {bomb}\nmerged:\n  <<: *b\n'
        return self.render(pairs)

    def _deep(self):
        depth = self.rng.choice((33, 100, 1000, 20_000))
        open_, close = ('[', ']') if self.rng.random() < 0.5 else ('{a: ', '}')
        pairs = self.base()
        i = self.rng.randrange(len(pairs))
        pairs[i] = (pairs[i][0], open_ * depth + '0.5' + close * depth)
        return self.render(pairs)

    def _binary(self):
        rng = self.rng
        pick = rng.random()
        if pick < 0.4:
            data = bytes(rng.randrange(256) for _ in range(rng.randint(1, 2000)))
            return data + b'\xff\xfe'          # never valid UTF-8
        text = self.render(self.base()).encode()
        cut = rng.randrange(len(text))
        if pick < 0.7:
            return text[:cut] + rng.choice((b'\x00', b'\x07', b'\x1b', b'\x7f', b'\xc3(',
                                            b'\xed\xa0\x80')) + text[cut:]
        return b'\xff\xfe' + text.decode().encode('utf-16-le')

    def _truncated(self):
        # Cut before the last key is complete: a key is always missing, or a bracket open.
        pairs = self.base()
        if self.kind == 'params':
            pairs.append(('unknown_last', '1.0'))
        text = self.render(pairs, wrap=False) if self.kind == 'params' else self.render(pairs)
        last = text.rstrip('\n').rfind('\n') + 1
        if self.kind == 'params':
            # Keep the typo's first letters so the cut document still has an unknown key.
            return text[:self.rng.randint(last + 1, len(text) - 1)]
        return text[:self.rng.randint(0, last + len(pairs[-1][0]) - 1)]

    def _syntax(self):
        text = self.render(self.base())
        junk = self.rng.choice(('{{{', ']]', ': : :', '\t- x', '"unclosed', "'unclosed",
                                '&', '*', '%YAML 9.9', '? [a]\n: b', '@x', '`x',
                                'key: [1, 2', '- a\nb: c'))
        lines = text.splitlines()
        lines.insert(self.rng.randrange(len(lines) + 1), junk)
        return '\n'.join(lines) + '\n'

    def _tags(self):
        pairs = self.base()
        i = self.rng.randrange(len(pairs))
        tag = self.rng.choice(('!!python/object/apply:os.system ["true"]',
                               '!!python/name:os.system', '!custom 1.0', '!!float "abc"',
                               '!!int "x"', '!!timestamp 2024-02-30', '!!binary "###"',
                               '!!omap [a, b]', '!!bool maybe', '!!str', '!!map [1]',
                               '!!timestamp nope', '!!int 0x', '!!float', '!!null x',
                               '!!seq {a: 1}', '!!set [a]', '!!pairs {a: 1}'))
        pairs[i] = (pairs[i][0], tag)
        return self.render(pairs)

    def _long_strings(self):
        pairs = self.base()
        n = self.rng.choice((300, 10_000, 60_000, 70_000, 200_000))
        where = self.rng.random()
        if where < 0.5:
            i = self.rng.randrange(len(pairs))
            pairs[i] = (pairs[i][0], repr('y' * n))
        else:
            pairs.append(('z' * n, '1.0'))
            if self.kind == 'pattern':
                pairs.append(('provenance', repr('p' * n)))
        return self.render(pairs)

    def _several_documents(self):
        text = self.render(self.base())
        return text + '---\n' + text

    def _oversized(self):
        text = self.render(self.base())
        return text + '# padding\n' * self.rng.randint(7000, 20_000)


CASES = ('wrong_value', 'missing_keys', 'extra_keys', 'not_a_mapping', 'aliases', 'deep',
         'binary', 'truncated', 'syntax', 'tags', 'long_strings', 'several_documents',
         'oversized')
LOADERS = {'pattern': load_pattern, 'params': load_params}


@pytest.mark.parametrize('kind', sorted(LOADERS))
def test_malformed_documents_are_one_short_model_input_error(tmp_path, kind):
    loader = LOADERS[kind]
    fuzzer = Fuzzer(seed=9 if kind == 'pattern' else 10, kind=kind)
    seen = set()
    path = tmp_path / 'doc.yaml'
    for n in range(DOCUMENTS):
        case, doc = fuzzer.document()
        seen.add(case)
        path.write_bytes(doc if isinstance(doc, bytes) else doc.encode('utf-8'))
        where = f'document {n} ({case}, {len(path.read_bytes())} bytes): {bytes(path.read_bytes()[:200])!r}'
        try:
            with time_bound(HANG_LIMIT):
                loaded = loader(path)
        except ModelInputError as exc:
            message = str(exc)
            assert '\n' not in message and len(message) < MESSAGE_LIMIT, \
                f'{where}\n-> {message[:500]!r}'
        except Exception as exc:  # noqa: BLE001 - any other exception is the failure looked for
            raise AssertionError(f'{where}\n-> {type(exc).__name__}: {str(exc)[:300]}') from None
        else:
            raise AssertionError(f'{where}\n-> accepted: {loaded!r:.300}')
    assert seen == set(CASES)


SAMPLES = ('aliases', 'binary', 'deep', 'truncated', 'long_strings', 'wrong_value')


@pytest.mark.parametrize('kind', sorted(LOADERS))
def test_malformed_documents_through_the_cli_exit_2_with_one_line(tmp_path, kind):
    fuzzer = Fuzzer(seed=11, kind=kind)
    docs = {}
    while len(docs) < len(SAMPLES):
        case, doc = fuzzer.document()
        if case in SAMPLES and case not in docs:
            docs[case] = doc
    for case in SAMPLES[:3] if kind == 'params' else SAMPLES[3:]:
        path = tmp_path / f'{case}.yaml'
        doc = docs[case]
        path.write_bytes(doc if isinstance(doc, bytes) else doc.encode('utf-8'))
        args = ([str(path)] if kind == 'pattern'
                else [str(pattern_path('hill', 'hill')), '--params', str(path)])
        r = subprocess.run([sys.executable, '-m', 'hop_ros', 'analyze', *args],
                           capture_output=True, text=True, timeout=120)
        lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
        assert r.returncode == 2, (case, r.returncode, r.stderr[-1000:])
        assert len(lines) == 1 and len(lines[0]) < MESSAGE_LIMIT + 20, (case, r.stderr[-1000:])
        assert lines[0].startswith('hop-ros: error: ') and str(path) in lines[0], lines[0]
