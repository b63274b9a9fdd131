"""Modal dialogs: an operator prompt, a yes/no confirmation, the help screen."""

from __future__ import annotations

from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal, Vertical
from textual.screen import ModalScreen
from textual.widgets import Button, Static
from textual.widgets.button import ButtonVariant

KEYS = [
    ("1 / 2 / 3 / 4", "Procedures / Run / Rig / History tab"),
    ("s", "start the selected procedure (when its plan is valid)"),
    ("p", "pause the run (the IMU keeps recording)"),
    ("c", "continue a paused run"),
    ("a", "abort the run (asks first; the rig goes to its safe state)"),
    ("r", "resume the selected interrupted run (History)"),
    ("m", "certificate of the selected run (History; asks first)"),
    ("?", "this help"),
    ("q", "quit (asks first while a run is active, then aborts it safely)"),
    ("Tab / Shift+Tab", "move between fields; Enter presses a button"),
]


#: the prompt answer that ends the run (the engine aborts on it)
ABORT_CHOICE = "abort"
ABORT_QUESTION = "Abort the run? The heater goes off and the table stops."


class PromptScreen(ModalScreen[str]):
    """An operator prompt of the procedure, with one button per choice."""

    # a modal hides the app's keys; quitting and aborting must still work while the rig waits
    BINDINGS = [Binding("q", "app.quit_app", "Quit"), Binding("a", "app.abort", "Abort"),
                Binding("question_mark", "app.help", "Help")]

    DEFAULT_CSS = """
    PromptScreen { align: center middle; }
    PromptScreen > Vertical { width: 70; max-width: 95%; height: auto; border: thick $warning;
                              background: $surface; padding: 1 2; }
    PromptScreen #prompt-message { margin-bottom: 1; }
    PromptScreen Horizontal { height: auto; align-horizontal: center; }
    PromptScreen Button { margin: 0 1; }
    """

    def __init__(self, message: str, choices: list[str]) -> None:
        super().__init__()
        self.message, self.choices = message, choices

    def compose(self) -> ComposeResult:
        with Vertical():
            yield Static("[b]Operator action needed[/b]", id="prompt-title")
            yield Static(self.message, id="prompt-message", markup=False)
            with Horizontal():
                for i, choice in enumerate(self.choices):
                    variant: ButtonVariant = "error" if choice == "abort" else ("primary" if i == 0 else "default")
                    yield Button(choice, id=f"choice-{i}", variant=variant)

    def _safe_button(self) -> Button:
        """The first choice that does not end the run: Enter on the first focus answers it."""
        safe = next((i for i, c in enumerate(self.choices) if c != ABORT_CHOICE), 0)
        return self.query_one(f"#choice-{safe}", Button)

    def on_mount(self) -> None:
        self._safe_button().focus()

    def on_button_pressed(self, event: Button.Pressed) -> None:
        """Answer with the pressed choice; abort only once confirmed, as the ``a`` key asks."""
        event.stop()
        choice = self.choices[int((event.button.id or "choice-0").split("-")[1])]
        if choice != ABORT_CHOICE:
            self.dismiss(choice)
            return

        def confirmed(yes: bool | None) -> None:
            if yes:
                self.dismiss(choice)
            else:
                self._safe_button().focus()

        self.app.push_screen(ConfirmScreen(ABORT_QUESTION, yes="Abort run", no="Keep running"), confirmed)


class ConfirmScreen(ModalScreen[bool]):
    """Yes or no; Escape is no."""

    BINDINGS = [Binding("escape", "no", "No"), Binding("y", "yes", "Yes"), Binding("n", "no", "No")]
    DEFAULT_CSS = """
    ConfirmScreen { align: center middle; }
    ConfirmScreen > Vertical { width: 60; max-width: 95%; height: auto; border: thick $error;
                               background: $surface; padding: 1 2; }
    ConfirmScreen Horizontal { height: auto; align-horizontal: center; margin-top: 1; }
    ConfirmScreen Button { margin: 0 1; }
    """

    def __init__(self, question: str, yes: str = "Yes", no: str = "No") -> None:
        super().__init__()
        self.question, self.yes, self.no = question, yes, no

    def compose(self) -> ComposeResult:
        with Vertical():
            yield Static(self.question, markup=False)
            with Horizontal():
                yield Button(self.yes, id="yes", variant="error")
                yield Button(self.no, id="no", variant="primary")

    def on_mount(self) -> None:
        """No is the default: Enter on the first focus does not abort anything."""
        self.query_one("#no", Button).focus()

    def on_button_pressed(self, event: Button.Pressed) -> None:
        """Yes or no."""
        self.dismiss(event.button.id == "yes")

    def action_yes(self) -> None:
        """Yes."""
        self.dismiss(True)

    def action_no(self) -> None:
        """No."""
        self.dismiss(False)


class HelpScreen(ModalScreen[None]):
    """The key bindings."""

    BINDINGS = [Binding("escape,q,question_mark", "close", "Close")]
    DEFAULT_CSS = """
    HelpScreen { align: center middle; }
    HelpScreen > Vertical { width: 76; max-width: 98%; height: auto; max-height: 95%; border: thick $primary;
                            background: $surface; padding: 0 1; }
    """

    def compose(self) -> ComposeResult:
        rows = "\n".join(f"[b]{k:<16}[/b] {what}" for k, what in KEYS)
        with Vertical():
            yield Static("[b]Sixcal rig - keys[/b]\n")
            yield Static(rows)
            yield Static("\n[dim]Escape closes this help.[/dim]")

    def action_close(self) -> None:
        """Back to the app."""
        self.dismiss(None)
