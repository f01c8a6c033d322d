"""Log lines: journald gets the priority prefix, a pipe gets plain lines."""

import io
import logging

from daemon.service.logsetup import setup_logging


def log_once(environ):
    stream = io.StringIO()
    setup_logging(logging.INFO, stream=stream, environ=environ)
    logging.getLogger("uav_stca.links").warning("drone1: link lost; retrying in 1.0 s")
    logging.getLogger("uav_stca.links").debug("not shown")
    return stream.getvalue()


def test_under_systemd_lines_carry_the_syslog_priority():
    assert log_once({"JOURNAL_STREAM": "8:1234"}) == (
        "<4>uav_stca.links: drone1: link lost; retrying in 1.0 s\n")


def test_on_a_pipe_lines_are_plain():
    assert log_once({}) == "WARNING uav_stca.links: drone1: link lost; retrying in 1.0 s\n"
