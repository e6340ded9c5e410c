"""The access token gate of ``vega serve --token``: what a tab sees until it enters the token."""

from __future__ import annotations

import threading
import time


class TokenGate:
    """What a tab sees while the server wants an access token: a token field and an Unlock button.

    viser has no authentication of its own; the gate keeps the panels (and so every plan and every trip
    interaction) away from a tab until it enters the token. Each wrong try costs a second and is reported;
    after ``MAX_TRIES`` the gate stays closed for that tab (reload the page to try again).
    """

    MAX_TRIES = 5
    WRONG_DELAY_S = 1.0

    def __init__(self, app, gui, client=None, on_unlock=None) -> None:
        self.app = app
        self.client = client
        self.on_unlock = on_unlock
        self.tries = 0
        self.unlocked = False
        self.messages: list[str] = []
        self._lock = threading.Lock()
        self._md = gui.add_markdown("**VEGA route explorer**: this server needs an access token. Enter it and "
                                    "press **Unlock**.")
        self._field = gui.add_text("Access token", "")
        self._button = gui.add_button("Unlock", color="orange")

        @self._button.on_click
        def _(_event) -> None:
            self.try_token(self._field.value)

    def _say(self, text: str, error: bool = True) -> None:
        self.messages.append(text)
        if self.client is not None:
            try:
                self.client.add_notification("Access token", text, color="red" if error else None,
                                             auto_close_seconds=8.0)
            except Exception:
                pass

    def try_token(self, text) -> bool:
        """Check ``text`` against the token (constant time); unlock the tab on a match."""
        with self._lock:
            if self.unlocked:
                return True
            if self.tries >= self.MAX_TRIES:
                self._say("too many wrong tokens: reload the page to try again")
                return False
            if self.app.token_matches(text):
                self.unlocked = True
            else:
                self.tries += 1
                time.sleep(self.WRONG_DELAY_S)  # slows guessing down
                left = self.MAX_TRIES - self.tries
                self._say(f"wrong token ({left} tries left)" if left else
                          "wrong token: too many tries, reload the page to try again")
                if not left:
                    self._button.disabled = True
                return False
        for h in (self._md, self._field, self._button):
            h.remove()
        if self.on_unlock is not None:
            self.on_unlock()
        return True


__all__ = ["TokenGate"]
