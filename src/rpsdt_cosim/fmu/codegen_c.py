"""The C side of ``model.toml``: ``model_vars.h``, ``model_vars.c``, ``model_access.h``, ``buildDescription.xml``.

``model_vars.h`` / ``model_vars.c`` hold the value references and the variable table the glue checks
every call against; ``model_access.h`` holds the model's get/set accessors, generated from each
variable's ``field`` (the ModelState member that holds it), so model.c writes only the physics and the
values it computes (``compute_real()`` etc. for variables declared ``computed = true``). All are
generated into the build folder from the same :class:`~rpsdt_cosim.fmu.codegen.ModelSpec` as the
model description, so value references, types and start values cannot disagree.
"""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from collections.abc import Sequence

from rpsdt_cosim.fmu.codegen import ModelSpec, Variable
from rpsdt_cosim.fmu.codegen3 import time_value_reference

_C_TYPES = {"Real": "MODEL_REAL", "Integer": "MODEL_INTEGER", "Boolean": "MODEL_BOOLEAN", "String": "MODEL_STRING"}
# model type -> (suffix of the accessor names, C type of one value)
_ACCESS = {"Real": ("real", "double"), "Integer": ("integer", "int"), "Boolean": ("boolean", "int"),
           "String": ("string", "const char *")}


def c_header(spec: ModelSpec, guid: str) -> str:
    """``model_vars.h``: identity macros and a ``VR_<name>`` (and ``N_<name>`` for arrays) per variable."""
    by_vr = {v.vr: v for v in spec.variables}
    lines = [*_banner("model_vars.h", spec), "#ifndef RPSDT_MODEL_VARS_H", "#define RPSDT_MODEL_VARS_H", "",
             f"#define MODEL_IDENTIFIER {_c_string(spec.identifier)}", f"#define MODEL_GUID {_c_string(guid)}",
             "/* FMI 3.0 builds: the independent variable time, at the first free value reference */",
             f"#define MODEL_TIME_VR {time_value_reference(spec)}u", "",
             "enum {"]
    for c_name, first, count in spec.c_names:
        v = by_vr[first]
        unit = f" [{v.unit}]" if v.unit else ""
        lines.append(f"    VR_{c_name} = {first}, /* {v.type} {v.causality}{unit} */")
        if count:
            lines.append(f"    N_{c_name} = {count},")
    lines += ["};", "", "#endif", ""]
    return "\n".join(lines)


def c_table(spec: ModelSpec) -> str:
    """``model_vars.c``: the variable table ``MODEL_VARS`` and the value-reference index the glue uses."""
    rows = []
    for v in spec.variables:
        fields = [f".name = {_c_string(v.name)}", f".vr = {v.vr}u", f".type = {_C_TYPES[v.type]}",
                  f".causality = {_c_string(v.causality)}", f".variability = {_c_string(v.variability)}",
                  f".settable_init = {int(v.settable_init)}", f".settable_step = {int(v.settable_step)}"]
        if v.min is not None:
            fields += [".has_min = 1", f".min = {_c_double(v.min)}"]
        if v.max is not None:
            fields += [".has_max = 1", f".max = {_c_double(v.max)}"]
        if v.start is not None:
            fields.append(".has_start = 1")
            if v.type == "Real":
                fields.append(f".start_real = {_c_double(float(v.start))}")
            elif v.type == "String":
                fields.append(f".start_string = {_c_string(str(v.start))}")
            else:
                fields.append(f".start_int = {int(v.start)}")
        rows.append("    {" + ", ".join(fields) + "},")
    size = max(v.vr for v in spec.variables) + 1
    row_of = {v.vr: i for i, v in enumerate(spec.variables)}
    index = ", ".join(str(row_of.get(vr, -1)) for vr in range(size))
    return "\n".join([
        *_banner("model_vars.c", spec), '#include "model_api.h"', "", "const ModelVar MODEL_VARS[] = {", *rows, "};",
        "const size_t MODEL_N_VARS = sizeof MODEL_VARS / sizeof MODEL_VARS[0];",
        f"const int MODEL_VR_INDEX[] = {{{index}}};", f"const size_t MODEL_VR_INDEX_SIZE = {size};",
        f"const char MODEL_VR_RANGES[] = {_c_string(_ranges(sorted(row_of)))};", ""])


def c_access(spec: ModelSpec) -> str:
    """``model_access.h``: ``access_get_<type>`` / ``access_set_<type>`` and ``MODEL_ACCESSORS``.

    model.c includes it once, after ``struct ModelState``, and puts ``MODEL_ACCESSORS`` into its
    ``MODEL_DEF``. A getter returns the variable's field, or calls the model's ``compute_<type>(s, vr,
    value)`` for a computed one; a setter writes the field of every variable the glue lets be set.
    The glue has checked the value reference, type, causality and bounds before either runs.
    """
    groups = _groups(spec)
    lines = [*_banner("model_access.h", spec),
             " * Included once by model.c after struct ModelState; MODEL_ACCESSORS goes into its MODEL_DEF. */",
             "#ifndef RPSDT_MODEL_ACCESS_H", "#define RPSDT_MODEL_ACCESS_H", ""]
    if any(g[0].type == "String" and _settable(g) for g in groups):
        lines += ["#include <string.h>", ""]
    members: list[str] = []
    for type_, (suffix, c_type) in _ACCESS.items():
        typed = [g for g in groups if g[0].type == type_]
        if not typed:
            continue
        if any(g[0].field is None for g in typed):
            lines += [f"static fmi2Status compute_{suffix}(const ModelState *s, fmi2ValueReference vr, "
                      f"{c_type} *value);", ""]
        lines += _getter(typed, suffix, c_type)
        members.append(f".get_{suffix} = access_get_{suffix}")
        settable = [g for g in typed if _settable(g)]
        if settable:
            lines += _setter(settable, type_, suffix, c_type)
            members.append(f".set_{suffix} = access_set_{suffix}")
    lines += ["#define MODEL_ACCESSORS " + ", ".join(members), "", "#endif", ""]
    return "\n".join(lines)


def _groups(spec: ModelSpec) -> list[list[Variable]]:
    """The variables of each model.toml entry (one for a scalar, ``count`` for an array)."""
    by_vr = {v.vr: v for v in spec.variables}
    return [[by_vr[first + k] for k in range(max(count, 1))] for _, first, count in spec.c_names]


def _settable(group: list[Variable]) -> bool:
    return group[0].settable_init or group[0].settable_step


def _c_name(group: list[Variable]) -> str:
    return group[0].name.split("[")[0]


def _getter(groups: list[list[Variable]], suffix: str, c_type: str) -> list[str]:
    lines = [f"static fmi2Status access_get_{suffix}(const ModelState *s, fmi2ValueReference vr, {c_type} *value) {{"]
    scalars = [g[0] for g in groups if len(g) == 1 and "[" not in g[0].name]
    if scalars:
        lines.append("    switch (vr) {")
        lines += [f"    case VR_{v.name}: *value = s->{v.field}; return fmi2OK;" for v in scalars if v.field]
        computed = [v for v in scalars if v.field is None]
        if computed:
            lines += [f"    case VR_{v.name}:" for v in computed]
            lines.append(f"        return compute_{suffix}(s, vr, value);")
        lines += ["    default: break;", "    }"]
    for g in groups:
        if len(g) > 1 or "[" in g[0].name:
            name = _c_name(g)
            what = (f"return compute_{suffix}(s, vr, value);" if g[0].field is None else
                    f"{{ *value = s->{_array_field(g)}[vr - VR_{name}]; return fmi2OK; }}")
            lines.append(f"    if (IN_ARRAY(vr, VR_{name}, N_{name})) {what}")
    return [*lines, "    return fmi2Error;", "}", ""]


def _setter(groups: list[list[Variable]], type_: str, suffix: str, c_type: str) -> list[str]:
    value_type = "const char *" if type_ == "String" else c_type
    lines = [f"static fmi2Status access_set_{suffix}(ModelState *s, fmi2ValueReference vr, {value_type} value, "
             "ModelEnv *env) {"]
    scalars = [g[0] for g in groups if len(g) == 1 and "[" not in g[0].name]
    if scalars:
        lines.append("    switch (vr) {")
        lines += [f"    case VR_{v.name}: {_store(f's->{v.field}', type_)} return fmi2OK;" for v in scalars]
        lines += ["    default: break;", "    }"]
    for g in groups:
        if len(g) > 1 or "[" in g[0].name:
            name = _c_name(g)
            store = _store(f"s->{_array_field(g)}[vr - VR_{name}]", type_)
            lines.append(f"    if (IN_ARRAY(vr, VR_{name}, N_{name})) {{ {store} return fmi2OK; }}")
    return [*lines, '    model_log(env, fmi2Error, "value reference %u cannot be set", vr);', "    return fmi2Error;",
            "}", ""]


def _store(target: str, type_: str) -> str:
    if type_ == "Boolean":
        return f"{target} = value != 0;"
    if type_ == "String":  # a char array in ModelState (plain data, so the glue can copy the state)
        return (f"if (strlen(value) >= sizeof {target}) {{ model_log(env, fmi2Error, \"string of %u characters "
                f"does not fit (at most %u)\", (unsigned)strlen(value), (unsigned)(sizeof {target} - 1)); "
                f"return fmi2Error; }} memcpy({target}, value, strlen(value) + 1);")
    return f"{target} = value;"


def _array_field(group: list[Variable]) -> str:
    field = group[0].field or ""
    return field[:field.index("[")]


def build_description(identifier: str, c_files: list[str], compiler_options: str,
                      defines: Sequence[str] = ()) -> str:
    """``sources/buildDescription.xml`` (FMI 3.0 format, which FMI 2.0 tools also read)."""
    root = ET.Element("fmiBuildDescription", {"fmiVersion": "3.0"})
    config = ET.SubElement(root, "BuildConfiguration", {"modelIdentifier": identifier})
    files = ET.SubElement(config, "SourceFileSet", {"language": "C99", "compilerOptions": compiler_options})
    for name in c_files:
        ET.SubElement(files, "SourceFile", {"name": name})
    for define in defines:
        ET.SubElement(files, "PreprocessorDefinition", {"name": define})
    ET.SubElement(config, "Library", {"name": "m", "external": "true", "description": "the C math library (-lm)"})
    ET.indent(root, space="  ")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def _banner(file_name: str, spec: ModelSpec) -> list[str]:
    return [f"/* {file_name} - generated from {spec.source.parent.name}/model.toml by rpsdt_cosim.fmu.build;",
            " * do not edit: change model.toml and rebuild." + ("" if file_name == "model_access.h" else " */")]


def _c_double(x: float) -> str:
    text = repr(float(x))
    return text if any(c in text for c in ".eE") else text + ".0"


def _c_string(text: str) -> str:
    # JSON escapes are valid C escapes; "?" is escaped too, so no "??x" trigraph can form
    return json.dumps(text, ensure_ascii=True).replace("?", "\\?")


def _ranges(vrs: list[int]) -> str:
    """Sorted value references as text: [0, 1, 2, 5, 7, 8] -> "0..2, 5, 7..8"."""
    parts: list[str] = []
    first = prev = vrs[0]
    for vr in [*vrs[1:], None]:
        if vr is not None and vr == prev + 1:
            prev = vr
            continue
        parts.append(f"{first}..{prev}" if prev > first else str(first))
        if vr is not None:
            first = prev = vr
    return ", ".join(parts)
