"""Command-line options built from a settings dataclass's field metadata
(:func:`pfnav.planning.setting`), and the settings read back from the parsed options.

Each field's default and help text are written once, in the dataclass; ``pfnav plan`` and
``pfnav fit`` both add their options with :func:`add_settings_options`.
"""

from __future__ import annotations

import dataclasses


def add_settings_options(groups: dict, cls, only=None) -> None:
    """One option per field of the settings dataclass ``cls`` whose metadata names a
    ``flag`` (:func:`pfnav.planning.setting`): its default and help are the field's.
    ``only``: the field names to add (default: every flagged field)."""
    for f in dataclasses.fields(cls):
        md = f.metadata
        if not md.get("flag") or (only is not None and f.name not in only):
            continue
        shown = md.get("default_text", f.default)
        if isinstance(shown, bool):
            shown = "on" if shown else "off"
        kw = {"dest": f.name, "default": f.default, "help": f"{md['help']} (default: {shown})"}
        if md.get("action"):
            kw["action"] = md["action"]
        else:
            for key in ("metavar", "choices", "nargs"):
                if key in md:
                    kw[key] = md[key]
            if "parse" not in md:
                kw["type"] = md.get("type", type(f.default))
        groups[md.get("group", "planner")].add_argument(md["flag"], **kw)


def settings_from_args(cls, args):
    """``cls`` from the parsed options of :func:`add_settings_options` (``parse`` applied;
    a field without an option keeps its default)."""
    values = {}
    for f in dataclasses.fields(cls):
        md = f.metadata
        if md.get("flag") and hasattr(args, f.name):
            value = getattr(args, f.name)
            values[f.name] = md["parse"](value) if "parse" in md else value
    return cls(**values)
