#!/usr/bin/python3
"""Checks scenes/scene.schema.json against the scenes and against the C++ validator's test data.

Usage: /usr/bin/python3 check_scenes_schema.py <project source dir>

- the schema is a valid JSON Schema draft 2020-12 document;
- every scenes/*.json (but the schema) is valid;
- every tests/data/scenes_invalid/<field path>--<fault>.json is rejected, with an error at the
  field path its name gives (the same file, parsed by parseScene, must fail at scene.<field path>):
  a fault at "a.b" is reported by the schema at a.b, or at a as a missing or unknown field b.
"""

import json
import pathlib
import re
import sys

import jsonschema


def parse_field_path(text):
    """'pokes[1].barycentric[2]' -> ['pokes', 1, 'barycentric', 2]."""
    path = []
    for part in text.split("."):
        match = re.fullmatch(r"([A-Za-z_][A-Za-z0-9_]*)((?:\[\d+\])*)", part)
        if not match:
            raise ValueError(f"cannot read field path {text!r}")
        path.append(match.group(1))
        path.extend(int(index) for index in re.findall(r"\[(\d+)\]", match.group(2)))
    return path


def error_paths(error):
    """The field paths an error names: where it is, or the fields it says are missing or unknown."""
    where = list(error.absolute_path)
    if error.validator == "required" and isinstance(error.instance, dict):
        return [where + [key] for key in error.validator_value if key not in error.instance]
    if error.validator == "additionalProperties" and isinstance(error.instance, dict):
        known = error.schema.get("properties", {})
        return [where + [key] for key in error.instance if key not in known]
    return [where]


def main():
    if len(sys.argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    root = pathlib.Path(sys.argv[1])
    schema_path = root / "scenes" / "scene.schema.json"
    schema = json.loads(schema_path.read_text())
    jsonschema.Draft202012Validator.check_schema(schema)
    validator = jsonschema.Draft202012Validator(schema)
    failures = []

    scenes = sorted(p for p in (root / "scenes").glob("*.json") if p.name != schema_path.name)
    if not scenes:
        failures.append("no scenes in scenes/")
    for scene in scenes:
        errors = list(validator.iter_errors(json.loads(scene.read_text())))
        for error in errors:
            failures.append(f"{scene.name}: {'/'.join(map(str, error.absolute_path)) or '(root)'}: {error.message}")
        if not errors:
            print(f"valid    {scene.name}")

    invalid = sorted((root / "tests" / "data" / "scenes_invalid").glob("*.json"))
    if len(invalid) < 12:
        failures.append(f"only {len(invalid)} invalid scenes in tests/data/scenes_invalid (want at least 12)")
    for scene in invalid:
        if "--" not in scene.stem:
            failures.append(f"{scene.name}: name is not <field path>--<fault>.json")
            continue
        expected = parse_field_path(scene.stem.split("--", 1)[0])
        errors = list(validator.iter_errors(json.loads(scene.read_text())))
        if not errors:
            failures.append(f"{scene.name}: accepted by the schema, expected a fault at {expected}")
            continue
        named = [path for error in errors for path in error_paths(error)]
        if expected not in named:
            failures.append(f"{scene.name}: rejected, but at {named} rather than {expected}: "
                            + "; ".join(error.message for error in errors))
            continue
        print(f"rejected {scene.name}")

    for failure in failures:
        print(f"FAIL {failure}", file=sys.stderr)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
