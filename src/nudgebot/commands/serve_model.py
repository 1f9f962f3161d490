"""`nudgebot serve-model`: the embedded model behind an OpenAI-compatible server."""

from __future__ import annotations


def _serve(args) -> int:
    from nudgebot.planner.backends.llama_server import serve

    print(f"nudgebot serve-model: http://{args.host}:{args.port}/v1, model name '{args.alias}' "
          "(Ctrl-C stops it)", flush=True)
    serve(host=args.host, port=args.port, model_path=args.model, alias=args.alias, n_ctx=args.n_ctx,
          n_threads=args.threads)
    return 0


def register(subparsers) -> None:
    from nudgebot.planner.backends.llama_server import DEFAULT_ALIAS

    parser = subparsers.add_parser(
        "serve-model", help="serve the embedded model (or any GGUF) as an OpenAI-compatible server")
    parser.add_argument("--host", default="127.0.0.1", help="interface to bind (default: loopback only)")
    parser.add_argument("--port", type=int, default=8011)
    parser.add_argument("--model", default=None, help="a GGUF file (default: the shipped SmolLM2)")
    parser.add_argument("--alias", default=DEFAULT_ALIAS, help=f"model name for clients (default: {DEFAULT_ALIAS})")
    parser.add_argument("--n-ctx", type=int, default=8192, help="context length in tokens")
    parser.add_argument("--threads", type=int, default=2)
    parser.set_defaults(func=_serve)
