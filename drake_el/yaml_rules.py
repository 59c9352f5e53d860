"""The rules every YAML file of drake_el is read with (scenario and study
files): YAML 1.2 numbers (``1e-7`` is a number, as Drake's loader reads
it), no aliases, no key given twice, no list or mapping as a key, and no
integer that YAML 1.1 and 1.2 read differently. Errors are one-line
ScenarioErrors naming the file and the line.
"""

import functools
from pathlib import Path

from drake_el.scenario_error import ScenarioError


class HugeYamlInt:
    """A YAML integer beyond Python's int/str conversion limit (4300 digits),
    which PyYAML cannot build: refused by :func:`_check_structure`."""

    def __init__(self, digits: int):
        self.digits = digits

    def __repr__(self) -> str:
        return f"an integer of {self.digits} digits"


def _yaml_versions_disagree(text: str) -> bool:
    """Whether YAML 1.2 reads an integer that PyYAML (YAML 1.1) resolved
    from ``text`` otherwise: digit separators (1_000), base 60 (1:30),
    binary (0b11), a signed hexadecimal (-0x1F), or a leading 0 before two
    or more digits (010 is octal 8; 07 and 00 read alike)."""
    signed = text[:1] in ("+", "-")
    digits = text[1:] if signed else text
    if "_" in digits or ":" in digits or digits.startswith("0b"):
        return True
    if digits.startswith("0x"):
        return signed
    return digits.startswith("0") and len(digits.lstrip("0")) >= 2


@functools.cache
def _yaml12_float_loader():
    """PyYAML's SafeLoader with YAML 1.2's float syntax: PyYAML (YAML 1.1)
    reads ``1e-7`` as a string, Drake's loader as a number; this walk must
    agree with Drake's. It refuses what the two YAML versions read
    differently (integers such as 010 or 1:30, floats with '_') and aliases.
    Built once (a class)."""
    import re

    import yaml

    class _NotAccepted(yaml.MarkedYAMLError):
        """Valid YAML that drake_el refuses."""

    class Loader(yaml.SafeLoader):
        def construct_mapping(self, node, deep=False):
            seen = set()
            for key_node, _ in node.value:
                if not isinstance(key_node, yaml.ScalarNode):  # ? [1, 2]: a list as a key
                    raise _NotAccepted(
                        None,
                        None,
                        "a list or mapping as a key; keys are names",
                        key_node.start_mark,
                    )
                key = self.construct_object(key_node, deep=deep)
                if key in seen:
                    line = key_node.start_mark.line + 1
                    raise yaml.constructor.ConstructorError(
                        None, None, f"duplicate key {key!r} (line {line})", key_node.start_mark
                    )
                seen.add(key)
            return super().construct_mapping(node, deep=deep)

        def compose_node(self, parent, index):
            # An alias repeats a node; nested aliases make a few hundred bytes
            # expand to millions of values ("billion laughs"): refused.
            if self.check_event(yaml.AliasEvent):
                event = self.peek_event()
                raise _NotAccepted(
                    None,
                    None,
                    f"an alias (*{event.anchor}) is not accepted; write the values out",
                    event.start_mark,
                )
            return super().compose_node(parent, index)

        def construct_yaml_int(self, node):
            if _yaml_versions_disagree(node.value):
                # PyYAML (and so Drake's loader) reads YAML 1.1's integers:
                # 010 as 8, 1:30 as 90, 0b11 as 3, 1_000 as 1000; YAML 1.2
                # reads 010 as 10 and the others as strings.
                raise _NotAccepted(
                    None,
                    None,
                    f"{node.value!r} is an integer that YAML 1.1 and 1.2 read differently "
                    "(a leading 0, base 60, 0b, a signed 0x or '_'); write it in plain decimal",
                    node.start_mark,
                )
            try:
                return super().construct_yaml_int(node)
            except ValueError:  # beyond Python's int/str conversion limit
                return HugeYamlInt(sum(c.isdigit() for c in node.value))

    Loader.add_constructor("tag:yaml.org,2002:int", Loader.construct_yaml_int)
    Loader.NotAccepted = _NotAccepted
    Loader.yaml_implicit_resolvers = {
        k: [(tag, rx) for tag, rx in v if tag != "tag:yaml.org,2002:float"]
        for k, v in yaml.SafeLoader.yaml_implicit_resolvers.items()
    }
    Loader.add_implicit_resolver(
        "tag:yaml.org,2002:float",
        re.compile(
            r"""^(?:[-+]?[0-9]+\.[0-9]*(?:[eE][-+]?[0-9]+)?
            |[-+]?[0-9]+(?:[eE][-+]?[0-9]+)
            |[-+]?\.[0-9]+(?:[eE][-+]?[0-9]+)?
            |[-+]?\.(?:inf|Inf|INF)
            |\.(?:nan|NaN|NAN))$""",
            re.X,
        ),
        list("-+0123456789."),
    )
    return Loader


def _yaml_problem(e) -> str:
    """A PyYAML error as 'line L, column C: problem' (its own text quotes
    the source with a caret on further lines)."""
    mark = getattr(e, "problem_mark", None)
    problem = getattr(e, "problem", None)
    if mark is None or not problem:
        return " ".join(str(e).split())
    context = getattr(e, "context", None)
    where = f"line {mark.line + 1}, column {mark.column + 1}"
    return f"{where}: {problem}" + (f" ({context})" if context else "")


def read_text_file(filename, what: str) -> str:
    """The UTF-8 text of ``filename`` (a ``what`` file: "scenario",
    "study"), or ScenarioError naming it: a folder, a missing file, not
    text, unreadable. Not is_file(): /dev/stdin, /dev/null and a FIFO
    (bash's <(...)) are read like a file."""
    where, path = str(filename), Path(filename)
    if path.is_dir():
        raise ScenarioError(f"{where}: is a directory, not a {what} file")
    if not path.exists():
        raise ScenarioError(f"{where}: no such {what} file")
    try:
        return path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise ScenarioError(f"{where}: not a text (UTF-8) file") from None
    except OSError as e:
        raise ScenarioError(f"{where}: cannot be read: {e.strerror or e}") from None


def parse(where: str, text: str):
    """The raw YAML document of ``text`` (None when it is empty) read with
    these rules; ScenarioError naming ``where`` and the line otherwise."""
    import yaml

    try:
        return yaml.load(text, Loader=_yaml12_float_loader())
    except yaml.YAMLError as e:
        if isinstance(e, _yaml12_float_loader().NotAccepted):
            raise ScenarioError(f"{where}: {_yaml_problem(e)}") from None
        raise ScenarioError(f"{where}: not valid YAML: {_yaml_problem(e)}") from None
    except RecursionError:
        raise ScenarioError(
            f"{where}: not a scenario: its lists or mappings nest too deeply"
        ) from None
