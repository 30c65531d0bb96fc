"""`dirax view`: a local editing page for a program's parameters and its animate() function.

On top of the GLSL export (`dirax.export`): `session` holds the program and its values,
`values` checks what the page sends, `server` serves the page (`page.html`, `page.js`) on
127.0.0.1. The command line is `dirax.cli.view`.
"""

from dirax.view.server import DEFAULT_PORT, ViewServer, make_server
from dirax.view.session import ViewSession

__all__ = ["DEFAULT_PORT", "ViewServer", "ViewSession", "make_server"]
