/* requirements.c: the FMU's resources/requirements.txt checked in the running Python, at
 * fmi2Instantiate before the slave module is imported (fmi2cs.c).
 *
 * Every line "NAME" or "NAME>=MINIMUM" (the form foilcosim.fmumeta writes; a comment after '#'
 * and blank lines are skipped, other specifiers after the minimum are not checked) is looked up
 * with importlib.metadata.version(NAME), as pip sees the installed distributions of sys.path.
 * Version rule: the numeric components of the release, compared as integer tuples padded with
 * zeros: the leading "N(.N)*" of the version after an optional epoch "E!", so "1.26.4" >= "1.24"
 * (1, 26, 4) >= (1, 24, 0), and "2.0.0rc1" counts as its release (2, 0, 0); a version with no
 * leading number passes. The check is Python code compiled from the string below by each
 * loaded copy of this library (no module of its own: nothing is added to sys.modules). A
 * requirements text that passed once is not looked up again in the process: the set
 * sys._foilcosim_requirements_met remembers it for every copy of the layer (every FMU, every
 * extraction of one; each adds its resources folder to sys.path), since the lookups cost about
 * 1 ms per package.
 *
 * One unmet line or more: one message naming each line with "not installed" or the version
 * found, the Python looked in (sys.executable, sys.prefix) and the pip command that installs
 * them all with that Python (sys.executable; in a C host whose sys.executable is the host
 * program: $VIRTUAL_ENV/bin/python, else sys.prefix/bin/python3).
 */
#define _GNU_SOURCE
#include "instance.h"

#include <stdio.h>
#include <stdlib.h>

static const char CHECK_SOURCE[] =
    "import os, re, sys\n"
    "_MET = '_foilcosim_requirements_met'\n"
    "def _release(version):\n"
    "    m = re.match(r'\\s*(?:\\d+!)?(\\d+(?:\\.\\d+)*)', version)\n"
    "    return tuple(int(p) for p in m.group(1).split('.')) if m else None\n"
    "def _at_least(found, minimum):\n"
    "    a, b = _release(found), _release(minimum)\n"
    "    if a is None or b is None:\n"
    "        return True\n"
    "    n = max(len(a), len(b))\n"
    "    return a + (0,) * (n - len(a)) >= b + (0,) * (n - len(b))\n"
    "def _pip_python():\n"
    "    exe = sys.executable or ''\n"
    "    if os.path.basename(exe).startswith('python'):\n"
    "        return exe\n"
    "    venv = os.environ.get('VIRTUAL_ENV', '')\n"
    "    for cand in (os.path.join(venv, 'bin', 'python') if venv else '',\n"
    "                 os.path.join(sys.prefix, 'bin', 'python3')):\n"
    "        if cand and os.path.exists(cand):\n"
    "            return cand\n"
    "    return 'python3'\n"
    "def check(resources):\n"
    "    try:\n"
    "        with open(os.path.join(resources, 'requirements.txt'), encoding='utf-8') as f:\n"
    "            text = f.read()\n"
    "    except FileNotFoundError:\n"
    "        return None\n"
    "    met = sys.__dict__.setdefault(_MET, set())\n"
    "    if text in met:\n"
    "        return None\n"
    "    from importlib import metadata\n"
    "    failed = []\n"
    "    for raw in text.splitlines():\n"
    "        line = raw.split('#', 1)[0].strip()\n"
    "        m = re.match(r'([A-Za-z0-9][A-Za-z0-9._-]*)\\s*(?:>=\\s*([^\\s,;]+))?', line)\n"
    "        if not m:\n"
    "            continue\n"
    "        try:\n"
    "            found = metadata.version(m.group(1))\n"
    "        except metadata.PackageNotFoundError:\n"
    "            failed.append((line, 'not installed'))\n"
    "            continue\n"
    "        if m.group(2) and not _at_least(found, m.group(2)):\n"
    "            failed.append((line, 'version ' + found + ' found'))\n"
    "    if not failed:\n"
    "        met.add(text)\n"
    "        return None\n"
    "    unmet = ', '.join(req + ' (' + why + ')' for req, why in failed)\n"
    "    args = ' '.join(\"'\" + req + \"'\" for req, _ in failed)\n"
    "    return ('the Python that runs this FMU lacks packages the FMU needs '\n"
    "            '(resources/requirements.txt): ' + unmet + '. Python looked in: '\n"
    "            + (sys.executable or '?') + ' (sys.executable), prefix ' + sys.prefix\n"
    "            + ' (sys.prefix). Install them with: ' + _pip_python() + ' -m pip install '\n"
    "            + args)\n";

static PyObject *check_fn = NULL; /* the compiled check(resources); the GIL guards it */

static PyObject *compile_check(void)
{
    PyObject *code = Py_CompileString(CHECK_SOURCE, "<foilcosim requirements check>",
                                      Py_file_input);
    PyObject *globals = code ? PyDict_New() : NULL;
    PyObject *fn = NULL;
    if (globals && PyDict_SetItemString(globals, "__builtins__", PyEval_GetBuiltins()) == 0) {
        PyObject *name = PyUnicode_FromString("foilcosim_requirements_check");
        if (name && PyDict_SetItemString(globals, "__name__", name) == 0) {
            PyObject *done = PyEval_EvalCode(code, globals, globals);
            fn = done ? PyDict_GetItemString(globals, "check") : NULL; /* borrowed */
            Py_XINCREF(fn);
            Py_XDECREF(done);
        }
        Py_XDECREF(name);
    }
    if (!fn && !PyErr_Occurred())
        PyErr_SetString(PyExc_RuntimeError, "the requirements check defines no check()");
    Py_XDECREF(globals);
    Py_XDECREF(code);
    return fn;
}

/* 1 if the text of <resources>/requirements.txt is in sys._foilcosim_requirements_met (met
 * before in this process), else 0 (no exception left). */
static int met_before(const char *resources)
{
    PyObject *met = PySys_GetObject("_foilcosim_requirements_met"); /* borrowed */
    if (!met || !PySet_Check(met)) return 0;
    char *path = NULL, *text = NULL;
    if (asprintf(&path, "%s/requirements.txt", resources) < 0) return 0;
    FILE *f = fopen(path, "rb");
    free(path);
    if (!f) return 0;
    size_t size = 0, cap = 0, got = 1;
    while (got > 0) {
        if (size + 4096 > cap) {
            char *more = realloc(text, cap = size + 8192);
            if (!more) break;
            text = more;
        }
        got = fread(text + size, 1, cap - size, f);
        size += got;
    }
    fclose(f);
    PyObject *key = text ? PyUnicode_DecodeUTF8(text, (Py_ssize_t)size, "strict") : NULL;
    free(text);
    int found = key ? PySet_Contains(met, key) : 0;
    Py_XDECREF(key);
    PyErr_Clear();
    return found == 1;
}

int requirements_problem(const char *resources, char **message)
{
    *message = NULL;
    if (met_before(resources)) return 0; /* no compile, no file parse in Python */
    if (!check_fn) check_fn = compile_check();
    if (!check_fn) return -1;
    PyObject *folder = PyUnicode_DecodeFSDefault(resources);
    PyObject *res = folder ? PyObject_CallFunctionObjArgs(check_fn, folder, NULL) : NULL;
    Py_XDECREF(folder);
    if (!res) return -1;
    if (res != Py_None) *message = pyhost_str(res);
    Py_DECREF(res);
    return *message ? 1 : 0;
}
