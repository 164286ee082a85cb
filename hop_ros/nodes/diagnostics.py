"""The simulator's loop report as a diagnostic_msgs/DiagnosticArray (msg_docs/diagnostics.md)."""

from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

LATE_WARN = 0.005   # more late steps than this fraction: level WARN


def loop_diagnostics(report: dict, name: str, hardware_id: str, stamp) -> DiagnosticArray:
    report = dict(report)
    latency = report.pop('reply_latency_s')
    values = {**report, **{f'reply_latency_{k}_s' if k != 'n' else 'replies': v
                           for k, v in latency.items()}}
    status = DiagnosticStatus(
        level=DiagnosticStatus.WARN if report['late_fraction'] > LATE_WARN or report['held_steps']
        else DiagnosticStatus.OK,
        name=f'{name}: loop', hardware_id=hardware_id,
        message=(f'{report["mode"]}, {report["late_steps"]} of {report["steps"]} steps late, '
                 f'{report["held_steps"]} held'),
        values=[KeyValue(key=k, value='' if v is None else str(v)) for k, v in values.items()])
    msg = DiagnosticArray(status=[status])
    msg.header.stamp = stamp
    return msg
