"""A UR e-Series controller emulator that the unmodified ur_rtde 1.6.5 client talks to.

Run it with ``breathless emulator --host 127.0.0.X [--log EVENTS.jsonl]`` or, in
tests and benchmarks, ``with start_emulator("127.0.0.X") as emu:`` (from
:mod:`.process`): a subprocess (the client holds the GIL while its constructors
wait, so the emulator can never share the client's process), SIGTERM on exit.

It speaks RTDE on 30004, the dashboard server on 29999 and takes scripts on
30001–30003; the uploaded ``rtde_control`` script is emulated command by
command (:mod:`.script`, :mod:`.state`), the UR5e is kinematic and steps at
500 Hz (:mod:`.motion`), and every decoded command goes to a JSON-lines event
log. The watchdog is enforced as a controller does (``setWatchdog``; see
:mod:`.state` for what the arm does when its client falls silent). Faults come from the side (``emu.inject("protective_stop")``, …, see
:meth:`.process.EmulatorHandle.inject`).

Modules: :mod:`.rtde` framing and recipes, :mod:`.script` the control script and
its command table, :mod:`.motion` motion laws, :mod:`.state` the controller,
:mod:`.dashboard` the dashboard protocol, :mod:`.server` sockets and threads,
:mod:`.process` the subprocess handle, :mod:`.cli` the command.
"""
