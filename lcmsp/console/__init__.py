"""The live coach console (``lcmsp serve``): a policy plays in the browser and is steered by instructions.

* :mod:`lcmsp.console.live`: :class:`~lcmsp.console.live.LiveMatch`, the match played
  episode after episode by :func:`marl.play.play` on a thread, paced, paused and
  restarted by hooks, with instructions applied by :mod:`lcmsp.instruct`;
* :mod:`lcmsp.console.scene`: what the page draws, read from the env (positions, not pixels);
* :mod:`lcmsp.console.messages`: the page's messages, validated into commands;
* :mod:`lcmsp.console.app`: the FastAPI app serving the page and the WebSocket stream.
"""
