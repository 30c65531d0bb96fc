# tree-sitter types every field child as optional; the grammar guarantees the fields read here
# mypy: disable-error-code="union-attr, arg-type"
"""A Shadertoy-style GLSL fragment shader -> the Python source of a dirax program.

The importer's front half (`dirax.glsl`, apps layer): tree-sitter parses the GLSL, and this
module walks the file's top level (#define, const, uniform, globals, functions) and writes one
Python statement per GLSL statement, the GLSL line in a comment, calling the DSL (`dx`) and
the GLSL runtime (`gl`, `dirax.glsl.runtime`). `dx.from_glsl` runs that source, so a program
imported from Python and one imported by `dirax import` are the same program. User functions
stay Python functions (a call inlines them while tracing); `out`/`inout` parameters come back
as extra return values. `mainImage(out vec4 fragColor, in vec2 fragCoord)` (or `void main()`
over `gl_FragCoord`) is the entry: fragCoord = (x, H - y) in layout pixels (Shadertoy's y
points up), iResolution = (W, H, 1), iTime a parameter when the shader reads it, and the
program's output is fragColor.rgb. Everything refused is collected into one GlslImportError.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

from tree_sitter import Node

from dirax.backends.glsl import HELPERS
from dirax.backends.glsl_shader import DISPLAY
from dirax.errors import GlslImportError
from dirax.glsl.annotations import Annotation, annotation, layout_size
from dirax.glsl.expressions import REFUSED_CALLS, Issue, Sym, Value, parse, python_name, text_of
from dirax.glsl.functions import FunctionWriter, walk
from dirax.glsl.statements import FunctionInfo, Param, zero_of

# dirax's own export helpers, recognised by their exact text, become the op they print;
# dx_display is the conversion `dirax render` applies itself when it writes an image
KNOWN_HELPERS = {
    "dx_pow": ("dx.pow", HELPERS["dx_pow"]),
    "dx_sqrt": ("dx.sqrt", HELPERS["dx_sqrt"]),
    "dx_log": ("dx.log", HELPERS["dx_log"]),
    "dx_atan2": ("dx.atan2", HELPERS["dx_atan2"]),
    "dx_display": ("gl.displayed", DISPLAY),
}
SHADERTOY_UNIFORMS = frozenset(
    {"iResolution", "iTime", "iTimeDelta", "iFrame", "iMouse", "iDate", "iFrameRate", "iSampleRate"}
)
TIME_RANGE = (0.0, 60.0)


@dataclass
class Unit:
    """What the file's top level declares, in source order."""

    defines: list[tuple[str, Node, str]] = field(default_factory=list)  # name, node, value text
    globals: list[tuple[Node, str, Node, bool]] = field(
        default_factory=list
    )  # decl, type, declarator, const
    uniforms: list[tuple[Node, str, str]] = field(default_factory=list)  # decl, type, name
    outputs: list[str] = field(default_factory=list)  # `out vec4 name;` of a main() shader
    functions: dict[str, FunctionInfo] = field(default_factory=dict)
    helpers: dict[str, str] = field(default_factory=dict)  # recognised dx_* export helpers


def _named(node: Node) -> list[Node]:
    return [c for c in node.named_children if c.type != "comment"]


def _normalised(code: str) -> str:
    code = re.sub(r"//[^\n]*", "", code)
    return " ".join(code.split())


def _is_known_helper(name: str, node: Node) -> bool:
    return name in KNOWN_HELPERS and _normalised(text_of(node)) == _normalised(
        KNOWN_HELPERS[name][1]
    )


class Translator:
    """One GLSL file -> Python source (`python()`), or a GlslImportError listing every issue."""

    def __init__(self, source: str, name: str, params=(), size=None, filename="<glsl>"):
        self.source = source
        self.lines = source.splitlines() or [""]
        self.name = name
        self.filename = filename
        self.wanted = list(params)
        self.issues: list[Issue] = []
        self.tree = parse(source)
        nodes = list(walk(self.tree.root_node))
        comments = [text_of(c) for c in nodes if c.type == "comment"]
        self.size = tuple(size) if size is not None else layout_size(comments) or (256, 256)
        self.syntax_errors(nodes)
        self.time_uses = [n for n in nodes if n.type == "identifier" and text_of(n) == "iTime"]

    def refuse(self, node: Node, what: str, advice: str) -> None:
        self.issues.append(Issue(node.start_point[0] + 1, node.start_point[1] + 1, what, advice))

    def trailing_comment(self, node: Node) -> str:
        """The `//` comment after `node` on its last line (a #define ends after its newline)."""
        row, column = node.end_point
        if column == 0 and row > node.start_point[0]:
            row, column = row - 1, len(self.lines[row - 1])
        line = self.lines[row] if row < len(self.lines) else ""
        if node.type == "preproc_def":
            column = 0  # the comment is part of the #define's value text
        at = line.find("//", column)
        return line[at:] if at >= 0 else ""

    # --- the top level --------------------------------------------------------------------

    def collect(self) -> Unit:
        unit = Unit()
        for node in _named(self.tree.root_node):
            kind = node.type
            if kind == "preproc_def":
                value = node.child_by_field_name("value")
                text = re.sub(r"//.*|/\*.*?\*/", "", text_of(value)).strip() if value else "1"
                unit.defines.append((text_of(node.child_by_field_name("name")), node, text))
            elif kind == "preproc_function_def":
                self.refuse(node, "a #define with arguments (a macro)", "write it as a function")
            elif kind in ("preproc_call", "preproc_directive"):
                continue  # #version, #extension, #pragma: nothing to do
            elif kind.startswith("preproc"):
                self.refuse(node, "conditional compilation (#if/#ifdef)", "keep one branch")
            elif kind == "function_definition":
                self.function(node, unit)
            elif kind == "declaration":
                self.global_declaration(node, unit)
            elif kind not in ("ERROR",):
                self.refuse(node, f"`{text_of(node).splitlines()[0]}` at file scope", "remove it")
        return unit

    def syntax_errors(self, nodes: list[Node]) -> None:
        for node in nodes:
            precision = node.parent is not None and text_of(node.parent).startswith("precision")
            if node.type == "ERROR" or (node.is_missing and not precision):
                shown = text_of(node).splitlines()[0][:40] if text_of(node) else node.type
                self.refuse(
                    node, f"GLSL syntax error near `{shown}`", "fix the shader so it compiles"
                )

    def global_declaration(self, node: Node, unit: Unit) -> None:
        type_node = node.child_by_field_name("type")
        declarators = node.children_by_field_name("declarator")
        if type_node is None or not declarators or text_of(node).startswith("precision"):
            return  # `precision highp float;` and prototypes
        glsl_type = text_of(type_node)
        words = {text_of(c) for c in node.children if not c.is_named or c.type == "type_qualifier"}
        words |= set(
            " ".join(text_of(c) for c in node.children if c.type == "type_qualifier").split()
        )
        for decl in declarators:
            if decl.type == "function_declarator":
                continue  # a prototype
            if "uniform" in words:
                name = text_of(decl)
                if name.startswith("iChannel"):
                    self.refuse(decl, f"the texture input {name}", REFUSED_CALLS["texture"])
                elif name not in SHADERTOY_UNIFORMS:
                    unit.uniforms.append((node, glsl_type, name))
            elif "out" in words:
                unit.outputs.append(text_of(decl))
            elif "in" in words:
                self.refuse(decl, f"the input `{text_of(decl)}`", "make it a uniform or a const")
            elif glsl_type.startswith("struct") or type_node.type == "struct_specifier":
                self.refuse(node, "a struct", "use vectors and separate variables")
            else:
                unit.globals.append((node, glsl_type, decl, "const" in words))

    def function(self, node: Node, unit: Unit) -> None:
        declarator = node.child_by_field_name("declarator")
        name = text_of(declarator.child_by_field_name("declarator"))
        if _is_known_helper(name, node):
            unit.helpers[name] = KNOWN_HELPERS[name][0]
            return
        params: list[Param] = []
        for p in _named(declarator.child_by_field_name("parameters")):
            words = text_of(p).split()
            qualifier = next((w for w in words if w in ("in", "out", "inout")), "in")
            type_node, name_node = (
                p.child_by_field_name("type"),
                p.child_by_field_name("declarator"),
            )
            if type_node is None or name_node is None:
                continue  # `void` parameter lists
            if name_node.type != "identifier":
                self.refuse(p, "an array parameter", "pass the components separately")
                continue
            params.append(Param(text_of(name_node), text_of(type_node), qualifier))
        calls = {
            text_of(c.child_by_field_name("function"))
            for c in walk(node.child_by_field_name("body"))
            if c.type == "call_expression"
        }
        info = FunctionInfo(
            name, python_name(name), text_of(node.child_by_field_name("type")), params, node, calls
        )
        unit.functions[name] = info

    def reads_time(self, use: Node, unit: Unit) -> bool:
        """Whether this use of iTime can change the picture: any use but an argument to a
        user function whose parameter there is never read (dirax's `animate(color, pos, t)`)."""
        arguments = use.parent
        if arguments is not None and arguments.type == "declaration":
            return False  # `uniform float iTime;` itself
        if arguments is None or arguments.type != "argument_list":
            return True
        callee = unit.functions.get(text_of(arguments.parent.child_by_field_name("function")))
        if callee is None:
            return True
        position = _named(arguments).index(use)
        if position >= len(callee.params):
            return True
        name = callee.params[position].name
        body = callee.node.child_by_field_name("body")
        return any(n.type == "identifier" and text_of(n) == name for n in walk(body))

    def check_recursion(self, unit: Unit) -> None:
        """Refuse every function that can reach itself through calls (it cannot be inlined)."""
        for name, info in unit.functions.items():
            seen, stack = set(), [c for c in info.calls if c in unit.functions]
            while stack:
                callee = stack.pop()
                if callee == name:
                    self.refuse(
                        info.node,
                        f"the function {name} is recursive",
                        "write the recursion as a for loop with a constant bound",
                    )
                    break
                if callee not in seen:
                    seen.add(callee)
                    stack.extend(c for c in unit.functions[callee].calls if c in unit.functions)


@dataclass
class ParamDecl:
    """A GLSL global that becomes a dirax parameter."""

    glsl: str  # its GLSL (and Python) name
    key: str  # its parameter name
    default: str  # Python text of its default
    lo: object
    hi: object
    line: int


class ModuleWriter(Translator):
    """The Python module: constants, PARAMS, functions, the program. See the module docstring."""

    def python(self) -> str:
        unit = self.collect()
        self.check_recursion(unit)
        self.globals: dict[str, Sym] = {"iResolution": Sym("iResolution", "vec3", True)}
        self.params: list[ParamDecl] = []
        self.top = FunctionWriter(self.lines, unit.functions, self.globals, unit.helpers)
        self.top.indent = 0
        self.top.scopes = [{}]
        self.in_program: list[str] = []  # globals assigned when the program runs
        self.mutable: list[str] = []
        if any(self.reads_time(use, unit) for use in self.time_uses):
            self.globals["iTime"] = Sym("iTime", "float", False)
            self.params.append(ParamDecl("iTime", "iTime", "0.0", *TIME_RANGE, -1))
        elif self.time_uses:  # never read (only passed on to a parameter nobody reads)
            self.globals["iTime"] = Sym("iTime", "float", True)
            self.top.lines.append("iTime = 0.0  # the shader's picture does not depend on iTime")
        for out in unit.outputs:  # a main() shader's `out vec4 fragColor;`
            self.globals[out] = Sym(python_name(out), "vec4", False)
            self.mutable.append(python_name(out))
            self.in_program.append(f"{python_name(out)} = gl.vec(4, 0.0)")
        if "main" in unit.functions:
            self.globals["gl_FragCoord"] = Sym("gl_FragCoord", "vec4", False)
        for node, *rest in sorted(self.top_level(unit), key=lambda item: item[0].start_byte):
            rest[0](node, *rest[1:])
        self.check_wanted()
        functions = [self.function_source(info, unit) for info in unit.functions.values()]
        program = self.program_source(unit)
        self.issues += self.top.issues
        if self.issues:
            raise GlslImportError(self.report())
        return self.assemble(functions, program)

    def top_level(self, unit: Unit):
        for name, node, value in unit.defines:
            yield node, self.define, name, value
        for node, glsl_type, decl, const in unit.globals:
            yield node, self.global_variable, glsl_type, decl, const
        for node, glsl_type, name in unit.uniforms:
            yield node, self.uniform, glsl_type, name

    def report(self) -> str:
        issues = sorted(set(self.issues), key=lambda i: (i.line, i.column))
        listed = "\n".join(f"  {self.filename}:{issue}" for issue in issues)
        return (
            f"{self.filename}: cannot import this shader; {len(issues)} construct(s) are not "
            f"supported:\n{listed}\nSee docs/glsl.md for the subset dirax imports."
        )

    # --- globals ------------------------------------------------------------------------------

    def define(self, node: Node, name: str, text: str) -> None:
        value = self.top.expr_text(text, node)
        self.constant(node, name, value, value.type)

    def global_variable(self, node: Node, glsl_type: str, decl: Node, const: bool) -> None:
        if decl.type != "init_declarator":
            if decl.type != "identifier":
                self.refuse(decl, "an array", "use separate variables or a vector")
                return
            name = text_of(decl)
            self.globals[name] = Sym(python_name(name), glsl_type, False)
            self.mutable.append(python_name(name))
            self.in_program.append(
                f"{python_name(name)} = {zero_of(glsl_type)}{self.comment(node)}"
            )
            return
        target = decl.child_by_field_name("declarator")
        if target.type != "identifier":
            self.refuse(decl, "an array", "use separate variables or a vector")
            return
        value = self.top.expr(decl.child_by_field_name("value"))
        name = text_of(target)
        if not const:
            self.globals[name] = Sym(python_name(name), glsl_type, False)
            self.mutable.append(python_name(name))
            self.in_program.append(f"{python_name(name)} = {value.text}{self.comment(node)}")
            return
        self.constant(node, name, value, glsl_type)

    def constant(self, node: Node, name: str, value: Value, glsl_type: str) -> None:
        py = python_name(name)
        note = self.param_annotation(node)
        if note is not None or name in self.wanted:
            self.param(node, name, glsl_type, value.text, note)
            return
        self.globals[name] = Sym(py, glsl_type, value.const)
        line = f"{py} = {value.text}{self.comment(node)}"
        if value.const:
            self.top.lines.append(line)
        else:  # depends on a parameter: computed when the program runs
            self.mutable.append(py)
            self.in_program.append(line)

    def uniform(self, node: Node, glsl_type: str, name: str) -> None:
        note = self.param_annotation(node)
        if glsl_type not in ("float", "vec2", "vec3", "vec4"):
            self.refuse(node, f"a {glsl_type} uniform", "declare float or vecN uniforms")
            return
        n = 1 if glsl_type == "float" else int(glsl_type[-1])
        lo, hi = (note.lo, note.hi) if note is not None else (-1.0, 1.0)
        if note is not None and note.default is not None:
            default = note.default
            if n > 1 and not isinstance(default, tuple):
                default = (default,) * n
        else:
            mid = [(a + b) / 2 for a, b in zip(_tuple(lo, n), _tuple(hi, n), strict=True)]
            default = mid[0] if n == 1 else tuple(mid)
        self.param(node, name, glsl_type, repr(default), note, lo, hi)

    def param_annotation(self, node: Node) -> Annotation | None:
        try:
            return annotation(self.trailing_comment(node))
        except ValueError as error:
            self.refuse(node, "an unreadable `// dirax: param` comment", str(error))
            return None

    def param(self, node, name, glsl_type, default_text, note, lo=None, hi=None) -> None:
        if glsl_type not in ("float", "int", "vec2", "vec3", "vec4"):
            self.refuse(
                node, f"the {glsl_type} {name} as a parameter", "parameters are float or vecN"
            )
            return
        if lo is None:
            if note is not None:
                lo, hi = note.lo, note.hi
            else:
                lo, hi = "gl.around", None
        key = note.name if note is not None and note.name else name
        self.globals[name] = Sym(
            python_name(name), "float" if glsl_type == "int" else glsl_type, False
        )
        self.params.append(ParamDecl(name, key, default_text, lo, hi, node.start_point[0]))

    def check_wanted(self) -> None:
        known = {d.glsl for d in self.params} | {d.key for d in self.params}
        missing = [w for w in self.wanted if w not in known]
        if missing:
            raise GlslImportError(
                f"{self.filename}: --params names {', '.join(missing)}, but the shader has no "
                "const, #define or uniform of that name (parameters are float or vecN values)"
            )

    def comment(self, node: Node) -> str:
        row = node.start_point[0]
        return f"  # {row + 1}: {self.lines[row].strip()}"

    # --- functions and the program -------------------------------------------------------------

    def function_source(self, info: FunctionInfo, unit: Unit) -> list[str]:
        writer = FunctionWriter(self.lines, unit.functions, self.globals, unit.helpers)
        writer.filename = self.filename
        body = writer.body(info)
        self.issues += writer.issues
        return body

    def program_source(self, unit: Unit) -> list[str]:
        entry = unit.functions.get("mainImage") or unit.functions.get("main")
        if entry is None:
            self.issues.append(
                Issue(
                    1,
                    1,
                    "no entry point",
                    "define void mainImage(out vec4 fragColor, in vec2 fragCoord)",
                )
            )
            return []
        setup = [f"{python_name(d.glsl)} = p.{d.key}" for d in self.params]
        fn = _program_name(self.name)
        names = [python_name(d.glsl) for d in self.params] + self.mutable
        lines = [
            f"@dx.program(params=PARAMS, size=SIZE, name={self.name!r})",
            f"def {fn}(x, y, p):",
            f'    """{self.name} at pixel (x, y), layout pixels, y down: fragColor.rgb."""',
        ]
        if entry.name == "main":
            names.append("gl_FragCoord")
        if names:
            lines.append(f"    global {', '.join(dict.fromkeys(names))}")
        lines += [f"    {s}" for s in setup + self.in_program]
        coord = "dx.vec2(x, SIZE[1] - y)"  # Shadertoy's y points up
        if entry.name == "main":
            lines.append("    gl_FragCoord = dx.vec4(x, SIZE[1] - y, 0.5, 1.0)")
            out = unit.outputs[0] if unit.outputs else None
            if out is None:
                self.issues.append(
                    Issue(1, 1, "main() writes no `out vec4`", "declare out vec4 fragColor;")
                )
                return []
            lines += [f"    {entry.py}()", f"    return {python_name(out)}.rgb"]
            return lines
        args = [
            coord if p.type == "vec2" and p.qualifier == "in" else zero_of(p.type)
            for p in entry.params
        ]
        lines.append(f"    result = {entry.py}({', '.join(args)})")
        outs = entry.outs
        color = (
            "result"
            if len(outs) == 1 and entry.type == "void"
            else f"result[{0 if entry.type == 'void' else 1}]"
        )
        lines.append(f"    return {color}.rgb")
        return lines

    def assemble(self, functions: list[list[str]], program: list[str]) -> str:
        head = [
            f'"""{self.name}: a dirax program imported from {self.filename} by `dirax import`.',
            "",
            "One Python statement per GLSL statement; the comment after each is the GLSL line it",
            "came from. Control flow on traced values is traced: both sides of an `if` run and",
            "`gl.where(mask, new, old)` keeps the side that applies per pixel (see docs/glsl.md).",
            '"""',
            "",
            "import dirax as dx",
            "from dirax.glsl import runtime as gl",
            "",
            f"SIZE = {tuple(self.size)!r}  # the layout: iResolution.xy",
            "iResolution = dx.vec3(float(SIZE[0]), float(SIZE[1]), 1.0)",
            *self.top.lines,
            "",
            *(
                ["PARAMS = {", *[self.param_line(d) for d in self.params], "}"]
                if self.params
                else ["PARAMS: dict = {}"]
            ),
        ]
        parts = ["\n".join(head)] + ["\n".join(f) for f in functions] + ["\n".join(program)]
        return "\n\n\n".join(parts) + "\n"

    def param_line(self, d: ParamDecl) -> str:
        default = (
            d.default
            if re.fullmatch(r"-?[\d.e+-]+|\([^()]*\)", d.default)
            else f"gl.default({d.default})"
        )
        around = d.lo == "gl.around"  # named by --params without a range
        bounds = f"*gl.around({default})" if around else f"{d.lo!r}, {d.hi!r}"
        where = f"  # {d.line + 1}: {self.lines[d.line].strip()}" if d.line >= 0 else "  # seconds"
        return f"    {d.key!r}: dx.param({default}, {bounds}),{where}"


def _tuple(bound, n: int) -> tuple[float, ...]:
    return tuple(bound) if isinstance(bound, tuple) else (float(bound),) * n


def _program_name(name: str) -> str:
    stem = re.sub(r"\W", "_", name)
    return (stem if stem.isidentifier() else "shader") + "_image"
