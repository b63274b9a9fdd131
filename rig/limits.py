"""Bounds on what reading a procedure may cost, so a hostile or mistaken file fails fast with a message.

A procedure is data from whoever wrote it; without bounds a billion-laughs alias file, a
``repeat: {count: 1000000000}`` or a 30-level include diamond runs ``rig validate`` out of memory
or for minutes. Each bound here is far above what the paper's campaign needs (the demo
campaign resolves to 92 plan steps through 4 includes; the deepest file nests 13 levels) and can be raised in the rig file's
``limits:`` block. The rig file is the place because it is the lab's own configuration, checked in
with the rig, while the procedure is the input the limits guard: a file must not lift its own bounds.
"""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field

# RecursionError sets the ceiling on nesting: building the document and pydantic validation
# recurse a few frames per level, and Python's default stack is 1000 frames.
YAML_DEPTH_CEILING = 200


class InputLimits(BaseModel):
    """Every bound on reading a procedure (and the rig, sensor and batch files), with its reason."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    # ruamel's round-trip parser reads ~50-100 kB/s on a busy lab PC: 256 KiB keeps the worst case to seconds
    max_file_bytes: int = Field(262_144, ge=1, description="size of one YAML file (procedures are a few KiB)")
    max_yaml_depth: int = Field(
        64, ge=1, le=YAML_DEPTH_CEILING, description="nesting of mappings and sequences in one file"
    )
    max_yaml_aliases: int = Field(100, ge=0, description="'*alias' references in one file")
    max_yaml_nodes: int = Field(
        200_000, ge=1, description="values in one file after expanding aliases (billion laughs)"
    )
    max_include_depth: int = Field(16, ge=1, description="include chain length (a includes b includes c ...)")
    max_includes: int = Field(500, ge=1, description="includes resolved for one plan, in total (fan-out)")
    max_repeat_count: int = Field(100_000, ge=1, description="'count' of one repeat")
    max_plan_steps: int = Field(
        100_000, ge=1, description="steps visited while unrolling repeat/for_each/include (plan size)"
    )
    max_label_width: int = Field(256, ge=1, description="width and precision in a '{name:spec}' format")
    max_text_length: int = Field(10_000, ge=1, description="length of a filled-in '{...}' string")


DEFAULT_LIMITS = InputLimits()

__all__ = ["DEFAULT_LIMITS", "YAML_DEPTH_CEILING", "InputLimits"]
