"""Messages of 422 invalid_request for bodies that fail the schema: each names the field, the
value sent and the field's unit (taken from the field's description in the OpenAPI schema, the
one place the units are written)."""

from __future__ import annotations

import re

UNIT = re.compile(r"\[(-|[^\],]*[A-Za-z][^\],]*)\]")  # "[m]", "[1/s]", "[-]"; not "[0, 1]"
MAX_ERRORS = 5


def message(errors: list[dict], schema: dict | None, components: dict) -> str:
    """One line of at most MAX_ERRORS errors of pydantic's ``errors`` (the closest branch of
    each union); ``schema``: the route's request body schema (or None), ``components``: the
    OpenAPI document's schemas its references point into."""
    text = "; ".join(_describe(e, schema, components) for e in _most_likely(errors)[:MAX_ERRORS])
    if len(errors) > MAX_ERRORS:
        text += f"; and {len(errors) - MAX_ERRORS} more"
    return text


def unit_at(loc: tuple, schema: dict | None, components: dict) -> str | None:
    """The unit written in the description nearest to the field at ``loc`` (pydantic's location
    below the body, union tags included), or None. A vector's elements take their field's."""
    nodes = [schema] if schema else []
    unit = None
    for part in loc:
        found = []
        for node in _branches(nodes, components):
            if isinstance(part, int) and "items" in node:
                found.append(node["items"])
            elif isinstance(part, str) and part in node.get("properties", {}):
                found.append(node["properties"][part])
        if not found:  # a union's tag (Pose, str, ...): the same field
            continue
        nodes = found
        unit = next((u for n in found if (u := _unit_of(n)) is not None), None) or (
            unit if isinstance(part, int) else None
        )
    return unit


def _unit_of(node: dict) -> str | None:
    match = UNIT.search(node.get("description", ""))
    return match.group(1) if match else None


def _branches(nodes: list[dict], components: dict) -> list[dict]:
    """The nodes with their references resolved and their unions' members listed."""
    out, todo = [], list(nodes)
    while todo:
        node = todo.pop()
        if "$ref" in node:
            todo.append(components.get(node["$ref"].rsplit("/", 1)[-1], {}))
            continue
        out.append(node)
        for key in ("anyOf", "oneOf", "allOf"):
            todo += node.get(key, [])
    return out


def _describe(err: dict, schema: dict | None, components: dict) -> str:
    if err.get("type") == "json_invalid":
        return f"body: not valid JSON ({err.get('ctx', {}).get('error', 'decode error')})"
    full = tuple(err.get("loc", ()))
    loc = full[1:] if full[:1] == ("body",) else full
    where = ".".join(str(p) for p in loc if not is_branch(str(p))) or "body"
    unit = unit_at(loc, schema, components) if full[:1] == ("body",) else None
    if unit:
        where += f" [{unit}]"
    got = repr(err.get("input"))
    got = got if len(got) <= 80 else got[:77] + "..."
    hint = ""
    last = str(loc[-1]) if loc else ""
    if last.endswith("yaw") and err.get("type", "").startswith(("less", "greater")):
        hint = " (radians; did you send degrees?)"
    return f"{where}: {err.get('msg', 'invalid')}{hint} (got {got})"


def _mismatch(branch, errs: list[dict]) -> bool:
    """A branch of another JSON type than the value sent (a name for an object, ...)."""
    sent = next(
        (e.get("input") for e in errs if len(e.get("loc", ())) and e["loc"][-1] == branch), None
    )
    if not isinstance(branch, str) or sent is None:
        return False
    return (branch[:1].isupper()) != isinstance(sent, dict)


def is_branch(part: str) -> bool:
    """A union member's tag in a validation error's location (Pose, Joints, str, ...)."""
    return part[:1].isupper() or part in ("str", "constrained-str")


def _most_likely(errors: list[dict]) -> list[dict]:
    """For a value that matches no branch of a union (a pose or joints, a container or a
    pendulum, a robot name or a URDF arm), the errors of the branch that came closest (the
    fewest errors under it) instead of every branch's."""
    by_branch: dict[tuple, list[dict]] = {}
    for e in errors:
        loc = tuple(e.get("loc", ()))
        for i, part in enumerate(loc):
            if isinstance(part, str) and is_branch(part):
                by_branch.setdefault(loc[:i], []).append(e)
                break
        else:
            by_branch.setdefault(loc, []).append(e)
    out = []
    for prefix, errs in by_branch.items():
        branches: dict = {}
        for e in errs:
            branches.setdefault(
                e["loc"][len(prefix)] if len(e["loc"]) > len(prefix) else "", []
            ).append(e)
        out += min(branches.items(), key=lambda kv: (_mismatch(kv[0], kv[1]), len(kv[1])))[1]
    return out
