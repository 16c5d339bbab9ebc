"""The API: REST for scripted tutors, a WebSocket per world for live state and input.

- :mod:`app.api.routes`: the routes, one module per resource, calling the worlds' owners;
- :mod:`app.api.schemas`: the requests' and answers' models (the OpenAPI document);
- :mod:`app.api.security`: who may call it (loopback, token, origins) and the bounds on a request;
- :mod:`app.api.serving`: how uvicorn serves it, held against slow and numerous clients.
"""
