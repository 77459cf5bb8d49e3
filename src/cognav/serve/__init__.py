"""The robot server: ``cognav serve`` serves an agent over HTTP, and the ``remote`` agent
drives it (a robot, or the embedded simulator standing in for one).

* :mod:`cognav.serve.protocol`: the request bodies (pydantic), their validation and the
  image codecs (PNG/JPEG RGB, 16-bit PNG or float32 depth, instance buffers);
* :mod:`cognav.serve.app`: :class:`~cognav.serve.app.RobotServer` (standard-library
  ``ThreadingHTTPServer``), sessions, limits and bearer-token authentication;
* :mod:`cognav.serve.client`: :class:`~cognav.serve.client.RemoteAgent`, the HTTP client
  that is an :class:`~cognav.agents.base.Agent` (``cognav run --agent remote:URL``).

This package's ``__init__`` imports nothing, so that the agent specs can import the client
without loading the server.
"""
