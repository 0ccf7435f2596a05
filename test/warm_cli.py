# Copyright 2026 omni_relay_controller maintainers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""Run a CLI as a real process forked from a warm interpreter: ``run`` is ``subprocess.run``.

The CLI tests start hundreds of ``python -m <tool>`` processes to check an exit status,
stderr lines and "no traceback"; each spent ~0.5 s of CPU importing numpy, yaml, rclpy and
our packages before it parsed its first argument. :func:`run` takes the same arguments as
``subprocess.run`` and returns a ``CompletedProcess``. For ``[sys.executable, '-m', MODULE,
*args]`` (and a console script of this interpreter) it asks a warm server -- one per test
process and (module, cwd, environment), started as ``python warm_cli.py`` in that cwd with
that environment, which has imported ``MODULE`` once under its own name and nothing else --
to ``os.fork()`` a child. The child gets the caller's stdin and two fresh pipes as fds 0, 1,
2, a fresh ``__main__``, ``sys.argv`` and ``sys.path[0]`` as the interpreter sets them, and
runs the module through ``runpy._run_module_as_main`` (what ``-m`` calls) or the script's
code; then it does what the interpreter does on the way out: a ``SystemExit`` gives the
status (a non-int code printed, status 1), any other exception goes to ``sys.excepthook``
(the traceback starts at the same frame as from a real ``-m`` run) and status 1, non-daemon
threads are joined, atexit handlers run, stdio is flushed (a failure is status 120), and an
unhandled Ctrl-C ends the child by SIGINT. The server reaps it with ``waitpid``, so the
status is the kernel's, a signal included (negative ``returncode``); ``timeout`` kills the
child and raises ``TimeoutExpired`` as ``subprocess.run`` does. Output is read from the
pipes to EOF, as ``communicate`` does.

A server forks only while it is fit: its import printed nothing (a real process would have
printed it into the captured stderr), only the main Python thread exists and the OS thread
count is what the import left (OpenBLAS's pool, LTTng's listeners, both fork-aware), and no
rclpy Context is initialised. Otherwise, and for anything else -- other interpreters,
``input=``, other keyword arguments, a cwd holding Python modules that could shadow an
import -- :func:`run` is plain ``subprocess.run``. Tests that need a fresh interpreter
(start-up time, Ctrl-C during import, signal dispositions, imports that depend on the
environment, a node's run on DDS that a test signals or times) keep calling ``subprocess``
themselves; a node that refuses its arguments is forked (test_cli_errors.py): the child
initialises rclpy itself, as a fresh process does.
"""

import ast
import atexit
import builtins
import importlib
import importlib.util
import json
import locale
import os
from pathlib import Path
import runpy
import select
import selectors
import signal
import socket
import subprocess
import sys
import threading
import time
import types

#: Set WARM_CLI=0 to run every call as a plain subprocess (to compare, or to rule it out).
ENABLED = os.environ.get('WARM_CLI', '1') != '0'
#: Variables a server may differ in from the call (the child gets the call's): pytest sets
#: PYTEST_CURRENT_TEST per test, and no import reads it.
VOLATILE = frozenset({'PYTEST_CURRENT_TEST'})
#: Longest wait for a server's imports.
START_TIMEOUT_S = 120
_SERVERS = {}
_LOCK = threading.Lock()


def _os_threads() -> int:
    return len(os.listdir('/proc/self/task'))


# ---------------------------------------------------------------- client (the test process)

def _target(args):
    """Return ('module', name, argv) or ('script', path, argv), or None (not forkable)."""
    args = [os.fspath(a) for a in args]
    if len(args) >= 3 and args[0] == sys.executable and args[1] == '-m':
        return 'module', args[2], [args[2], *args[3:]]
    if args and os.sep in args[0] and os.path.isfile(args[0]):
        try:
            with open(args[0], 'rb') as script:
                first = script.readline().rstrip(b'\n')
        except OSError:
            return None
        if first == b'#!' + os.fsencode(sys.executable):
            return 'script', os.path.abspath(args[0]), args
    return None


def _importables(folder: str):
    """Return the names ``folder`` (sys.path[0] of the run) offers to import."""
    try:
        return sorted(p.name for p in Path(folder).iterdir()
                      if p.suffix in ('.py', '.pyc', '.so') or (p / '__init__.py').exists())
    except OSError:
        return None


class _Server:
    """One warm interpreter; requests go over a Unix socket, fds with SCM_RIGHTS."""

    def __init__(self, kind, target, cwd, env):
        self.path0 = cwd if kind == 'module' else os.path.dirname(os.path.realpath(target))
        self.importables = _importables(self.path0)
        ours, theirs = socket.socketpair(socket.AF_UNIX, socket.SOCK_STREAM)
        self.proc = subprocess.Popen(
            [sys.executable, __file__, str(theirs.fileno()), kind, target],
            pass_fds=(theirs.fileno(),), cwd=cwd, env=env,
            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        theirs.close()
        self.sock = ours
        self._buffer = b''
        # Imports take seconds on a loaded machine; one that hangs is not worth a test's time.
        ready = json.loads(self._readline(START_TIMEOUT_S)
                           or '{"fit": false, "why": "no answer in time"}')
        self.fit = ready['fit'] and not self._printed()
        self.why = ready.get('why', '')

    def _readline(self, timeout=None) -> str:
        """Return the server's next line, '' at EOF or after ``timeout`` seconds."""
        deadline = None if timeout is None else time.monotonic() + timeout
        while b'\n' not in self._buffer:
            wait = None if deadline is None else deadline - time.monotonic()
            if wait is not None and (wait <= 0 or not select.select([self.sock], [], [], wait)[0]):
                return ''
            data = self.sock.recv(65536)
            if not data:
                return ''
            self._buffer += data
        line, self._buffer = self._buffer.split(b'\n', 1)
        return line.decode()

    def _printed(self) -> bool:
        """Whether the server wrote anything (a real process would show it to the test)."""
        for stream in (self.proc.stdout, self.proc.stderr):
            os.set_blocking(stream.fileno(), False)
            try:
                if stream.read():
                    return True
            except BlockingIOError:
                pass
        return False

    def run(self, args, argv, env, stdin_fd, timeout):
        out_r, out_w = os.pipe()
        err_r, err_w = os.pipe()
        request = {'argv': argv, 'env': env, 'orig_argv': list(map(os.fspath, args))}
        try:
            socket.send_fds(self.sock, [json.dumps(request).encode() + b'\n'],
                            [stdin_fd, out_w, err_w])
        finally:
            os.close(out_w)
            os.close(err_w)
        first = json.loads(self._readline() or '{"refused": "server gone"}')
        if 'refused' in first:
            os.close(out_r)
            os.close(err_r)
            self.fit, self.why = False, first['refused']
            return None
        pid = first['pid']
        deadline = None if timeout is None else time.monotonic() + timeout
        chunks = {out_r: [], err_r: []}
        timed_out = False
        with selectors.DefaultSelector() as selector:
            for fd in chunks:
                selector.register(fd, selectors.EVENT_READ)
            while selector.get_map():
                wait = None if deadline is None else max(0.0, deadline - time.monotonic())
                events = selector.select(wait)
                if not events and deadline is not None and time.monotonic() >= deadline:
                    timed_out = True
                    os.kill(pid, signal.SIGKILL)
                    break
                for key, _ in events:
                    data = os.read(key.fd, 65536)
                    if data:
                        chunks[key.fd].append(data)
                    else:
                        selector.unregister(key.fd)
        os.close(out_r)
        os.close(err_r)
        # The output ended; as subprocess.run, wait for the exit within what is left.
        wait = None if deadline is None or timed_out else max(0.0, deadline - time.monotonic())
        answer = self._readline(wait)
        if not answer and wait is not None and self.proc.poll() is None:
            # subprocess.run names the time that was left for the wait, as here.
            timed_out, timeout = True, wait
            os.kill(pid, signal.SIGKILL)
            answer = self._readline()
        if not answer:  # killed from outside: say so rather than guess a status
            self.fit, self.why = False, 'the server died during a run'
            raise RuntimeError(f'warm_cli: the server died while running {args}')
        status = json.loads(answer)['status']
        stdout, stderr = b''.join(chunks[out_r]), b''.join(chunks[err_r])
        if timed_out:
            raise subprocess.TimeoutExpired(args, timeout, stdout, stderr)
        return status, stdout, stderr

    def close(self):
        self.sock.close()
        try:
            self.proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        self.proc.stdout.close()
        self.proc.stderr.close()


def _close_servers():
    for server in _SERVERS.values():
        server.close()
    _SERVERS.clear()


def _decode(data: bytes, encoding, errors) -> str:
    """Decode the bytes as ``subprocess.run(text=True)`` does (universal newlines)."""
    text = data.decode(encoding or locale.getencoding(), errors or 'strict')
    return text.replace('\r\n', '\n').replace('\r', '\n')


def run(args, *, capture_output=False, stdout=None, stderr=None, stdin=None, timeout=None,
        check=False, cwd=None, env=None, text=None, universal_newlines=None, encoding=None,
        errors=None, **other):
    """``subprocess.run``, forked from a warm interpreter where that is the same (see above)."""
    plain = dict(capture_output=capture_output, stdout=stdout, stderr=stderr, stdin=stdin,
                 timeout=timeout, check=check, cwd=cwd, env=env, text=text,
                 universal_newlines=universal_newlines, encoding=encoding, errors=errors,
                 **other)
    target = _target(args) if ENABLED and not other else None
    captured = capture_output or (stdout == subprocess.PIPE and stderr == subprocess.PIPE)
    if target is None or not captured or stdin not in (None, subprocess.DEVNULL):
        return subprocess.run(args, **plain)
    kind, name, argv = target
    cwd = os.path.abspath(os.fspath(cwd)) if cwd is not None else os.getcwd()
    env = dict(os.environ if env is None else env)
    try:
        os.fstat(0)
    except OSError:
        return subprocess.run(args, **plain)
    key = (kind, name, cwd, tuple(sorted(i for i in env.items() if i[0] not in VOLATILE)))
    with _LOCK:
        server = _SERVERS.get(key)
        if server is None:
            if not _SERVERS:
                atexit.register(_close_servers)
            server = _SERVERS[key] = _Server(kind, name, cwd, env)
        answer = None
        # The server resolved its imports against sys.path[0] as it was when it started.
        if server.fit and server.importables is not None \
                and _importables(server.path0) == server.importables:
            stdin_fd = os.open(os.devnull, os.O_RDONLY) if stdin == subprocess.DEVNULL else 0
            try:
                answer = server.run(args, argv, env, stdin_fd, timeout)
            finally:
                if stdin_fd != 0:
                    os.close(stdin_fd)
    if answer is None:
        return subprocess.run(args, **plain)
    status, out, err = answer
    if text or universal_newlines or encoding or errors:
        out, err = _decode(out, encoding, errors), _decode(err, encoding, errors)
    proc = subprocess.CompletedProcess(args, status, out, err)
    if check:
        proc.check_returncode()
    return proc


# ---------------------------------------------------------------- server (the warm process)

def _fit():
    """Return why forking now would not give a fresh process's behaviour, or ''."""
    if threading.active_count() != 1:
        return f'{threading.active_count()} Python threads'
    # OpenBLAS stops its pool before a fork and starts it at its next call: fewer is fine.
    if _os_threads() > _BASELINE_THREADS:
        return f'{_os_threads()} OS threads, {_BASELINE_THREADS} after the import'
    rclpy = sys.modules.get('rclpy')
    if rclpy is not None and rclpy.ok():
        return 'an rclpy Context is initialised'
    if _sources() != _SOURCES:
        return 'a source file changed since the import'
    return ''


def _sources():
    """Return {file: mtime} of the imported modules (an edit would not reach a fork)."""
    files = {}
    for module in list(sys.modules.values()):
        path = getattr(module, '__file__', None)
        if path:
            try:
                files[path] = os.stat(path).st_mtime_ns
            except OSError:
                files[path] = None
    return files


def _exit_status(code) -> int:
    """Return the interpreter's exit status for ``SystemExit(code)`` (pythonrun.c)."""
    if code is None:
        return 0
    if isinstance(code, int):
        return code & 0xFF
    print(code, file=sys.stderr)
    return 1


def _child(kind, target, request):
    """Run ``target`` as the interpreter would, then end the process as it would."""
    argv, env = request['argv'], request['env']
    sys.orig_argv = request['orig_argv']
    main = types.ModuleType('__main__')
    main.__builtins__ = builtins
    main.__annotations__ = {}
    sys.modules['__main__'] = main
    sys.argv = list(argv) if kind == 'script' else ['-m', *argv[1:]]
    os.environ.clear()
    os.environ.update(env)
    if 'numpy' in sys.modules:
        # A fresh process seeds numpy's global generator from the OS; the fork copied one.
        sys.modules['numpy'].random.seed()
    status, interrupted = 0, False
    try:
        if kind == 'module':
            sys.path[0] = os.getcwd()
            runpy._run_module_as_main(target, alter_argv=True)
        else:
            sys.path[0] = os.path.dirname(os.path.realpath(target))
            with open(argv[0], 'rb') as script:
                code = compile(script.read(), argv[0], 'exec')
            main.__file__ = argv[0]
            main.__cached__ = None
            exec(code, main.__dict__)
    except SystemExit as stop:
        status = _exit_status(stop.code)
    except BaseException as error:  # noqa: B902 -- the interpreter reports whatever it was
        # The traceback starts below this frame, as a real run's starts at its first frame.
        error.__traceback__ = error.__traceback__.tb_next
        sys.excepthook(type(error), error, error.__traceback__)
        status, interrupted = 1, isinstance(error, KeyboardInterrupt)
    try:
        threading._shutdown()
    except BaseException:  # noqa: B902
        pass
    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            status = 120 if stream is sys.stdout else status
    if interrupted:
        signal.signal(signal.SIGINT, signal.SIG_DFL)
        os.kill(os.getpid(), signal.SIGINT)
    os._exit(status)


def _top_level_imports(tree, package: str):
    """Return the modules a module's body imports (module level, in try/if blocks too)."""
    names = []
    body = list(tree.body)
    while body:
        node = body.pop(0)
        if isinstance(node, ast.Import):
            names += [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ''
            if node.level:
                parts = package.split('.')[:len(package.split('.')) - node.level + 1]
                base = '.'.join(filter(None, [*parts, base]))
            names.append(base)
            names += [f'{base}.{alias.name}' for alias in node.names if alias.name != '*']
        elif isinstance(node, (ast.Try, ast.If)):
            body += node.body + getattr(node, 'handlers', []) + node.orelse
        elif isinstance(node, ast.ExceptHandler):
            body += node.body
    return names


def _preload(kind: str, target: str):
    """Import what ``target`` imports at its top level; ``target``'s own body does not run.

    A ``-m`` run imports the parent packages first, as ``find_spec`` does here. A name
    ``from X import name`` is imported as module ``X.name`` only if that module exists.
    """
    if kind == 'module':
        spec = importlib.util.find_spec(target)
        if spec is None or not spec.origin or not spec.origin.endswith('.py'):
            return
        origin, package = spec.origin, target.rpartition('.')[0]
        if spec.submodule_search_locations is not None:
            package = target
    else:
        origin, package = target, ''
    with open(origin, 'rb') as source:
        tree = ast.parse(source.read(), origin)
    for name in _top_level_imports(tree, package):
        if name in sys.modules or not name:
            continue
        parent = name.rpartition('.')[0]
        if parent in sys.modules and hasattr(sys.modules[parent], name[len(parent) + 1:]):
            continue
        try:
            if importlib.util.find_spec(name) is None:
                continue
        except (ImportError, ValueError):
            continue
        importlib.import_module(name)


def _serve(sock_fd: int, kind: str, target: str):
    global _BASELINE_THREADS
    sock = socket.socket(fileno=sock_fd)
    why = ''
    sys.path[0] = os.getcwd() if kind == 'module' else os.path.dirname(os.path.realpath(target))
    try:
        _preload(kind, target)
    except BaseException as error:  # noqa: B902 -- a real run would show it: do not serve
        why = f'the preload failed: {type(error).__name__}: {error}'
    sys.stdout.flush()
    sys.stderr.flush()
    _BASELINE_THREADS = _os_threads()
    _SOURCES.update(_sources())
    why = why or _fit()
    sock.sendall(json.dumps({'fit': not why, 'why': why}).encode() + b'\n')
    while True:
        try:
            message, fds, _flags, _addr = socket.recv_fds(sock, 1 << 20, 3)
        except OSError:
            break
        if not message:
            break
        while not message.endswith(b'\n'):  # a stream socket may split a long request
            more = sock.recv(1 << 20)
            if not more:
                return
            message += more
        request = json.loads(message)
        why = _fit()
        if why or len(fds) != 3:
            for fd in fds:
                os.close(fd)
            sock.sendall(json.dumps({'refused': why or 'fds'}).encode() + b'\n')
            continue
        pid = os.fork()
        if pid == 0:
            try:
                sock.close()
                for number, fd in enumerate(fds):
                    os.dup2(fd, number)
                    os.close(fd)
                _child(kind, target, request)
            finally:
                os._exit(70)
        for fd in fds:
            os.close(fd)
        sock.sendall(json.dumps({'pid': pid}).encode() + b'\n')
        _, wait_status = os.waitpid(pid, 0)
        sock.sendall(json.dumps({'status': os.waitstatus_to_exitcode(wait_status)}).encode()
                     + b'\n')


_BASELINE_THREADS = 0
_SOURCES = {}

if __name__ == '__main__':
    _serve(int(sys.argv[1]), sys.argv[2], sys.argv[3])
