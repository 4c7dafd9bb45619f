"""The chat protocol: what people can say to the team, in one table, and who answers what.

A chat line is a ``chat_t`` on BTNAO_CHAT, addressed to an agent's name or to "all". An agent
answers a line addressed to its name always (an unknown command gets a helpful answer) and a
line addressed to "all" only when it understands it, so agents' announcements to everyone draw
no answers; an answer goes to the asker with ``reply_to`` = the line's ``seq``, and answers are
never answered, so two agents cannot talk in a loop.

``CONTROL_COMMANDS`` is the one list of the control agent's commands: its dispatch and the
``help`` text both come from it. ``ROBOT_ORDERS`` are what a robot obeys, from the control
agent (``control_t``) or from a chat line addressed to it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from bt_nao.msgs.bt_nao_msgs import chat_t

ROBOT_ORDERS = ("start", "stop", "resume", "status")


@dataclass(frozen=True)
class Command:
    """One chat command: its words, its arguments' synopsis and what it does."""

    words: tuple[str, ...]  # e.g. ("map", "save")
    args: str  # e.g. "DIR", "[ROBOT]"
    help: str
    min_args: int = 0
    max_args: int = 0

    @property
    def name(self) -> str:
        return " ".join(self.words)

    def usage(self) -> str:
        return f"{self.name} {self.args}".strip()


CONTROL_COMMANDS: tuple[Command, ...] = (
    Command(("start",), "[ROBOT]", "give the start order: robots wait in their initial state until it comes",
            max_args=1),
    Command(("stop",), "[ROBOT]", "halt: the robots stand still at once and their trees pause", max_args=1),
    Command(("resume",), "[ROBOT]", "the stopped robots carry on where they were", max_args=1),
    Command(("status",), "", "each robot's lifecycle state, pose, battery where known, lost or not"),
    Command(("robots",), "", "the robots heard so far, and which are lost"),
    Command(("map", "save"), "DIR", "write the global map as DIR/map.png, map.yaml and map.pgm",
            min_args=1, max_args=1),
    Command(("help",), "", "this list"),
)


def help_text(commands: tuple[Command, ...] = CONTROL_COMMANDS) -> str:
    """One line per command: its usage and what it does."""
    width = max(len(c.usage()) for c in commands)
    return "commands:\n" + "\n".join(f"  {c.usage():<{width}}  {c.help}" for c in commands)


def parse_order(text: str) -> tuple[str, list[str]]:
    """(first word lower-cased, the other words) of a chat line; ("", []) for a blank one."""
    words = text.split()
    return (words[0].lower(), words[1:]) if words else ("", [])


def match_command(text: str, commands: tuple[Command, ...] = CONTROL_COMMANDS) -> tuple[Command | None, list[str], str]:
    """(command, its arguments, "") for a line naming one with the right number of arguments;
    (None, [], why) otherwise, ``why`` saying what to type instead."""
    words = text.split()
    if not words:
        return None, [], ""
    lowered = [w.lower() for w in words]
    for command in sorted(commands, key=lambda c: -len(c.words)):
        n = len(command.words)
        if tuple(lowered[:n]) == command.words:
            args = words[n:]
            if not command.min_args <= len(args) <= command.max_args:
                return None, [], f"usage: {command.usage()}"
            return command, args, ""
    prefixes = [c.usage() for c in commands if c.words[0] == lowered[0]]
    if prefixes:
        return None, [], f"usage: {', '.join(prefixes)}"
    return None, [], f"unknown command {words[0]!r}; commands: {', '.join(c.name for c in commands)} (help explains)"


def understands(text: str, commands: tuple[Command, ...] = CONTROL_COMMANDS) -> bool:
    """True when ``text`` is one of ``commands`` (right number of arguments included)."""
    return match_command(text, commands)[0] is not None


def chat_reply(msg: chat_t, me: str, answer: Callable[[str], str], understood: Callable[[str], bool]) -> chat_t | None:
    """The answer ``me`` owes to ``msg`` (see the module docstring), or None: ``answer(text)``
    gives its text; a line to "all" is answered only when ``understood(text)``."""
    if msg.sender == me or msg.reply_to or not msg.text.strip():
        return None
    if msg.recipient != me and not (msg.recipient == "all" and understood(msg.text)):
        return None
    text = answer(msg.text)
    if not text:
        return None
    reply = chat_t()
    reply.recipient, reply.text, reply.reply_to = msg.sender, text, msg.seq
    return reply
