"""``lvstab serve [CONFIG]``: the FE model as a UM-Bridge server (docs/umbridge.md)."""

import argparse
import sys

from workflows.cli.options import cluster_kwargs, cluster_options


def register(sub) -> None:
    p = sub.add_parser("serve", help="serve the onset model to UM-Bridge clients (UQLab, "
                       "MUQ, QMCPy, ...)")
    p.add_argument("config", nargs="?", metavar="CONFIG",
                   help="campaign YAML whose inputs, vehicle and solver apply; default: "
                        "the built-in campaign")
    p.add_argument("--host", default="127.0.0.1",
                   help="address to bind (default 127.0.0.1, this machine only: UM-Bridge "
                        "has no authentication)")
    p.add_argument("--port", type=int, default=4242, help="default 4242; 0: any free port")
    # the kernel runs in the server, or on an existing cluster given by these
    p.description = ("Serve the onset model over UM-Bridge; the kernel runs in the server "
                     "unless --scheduler or --scheduler-file names a dask cluster.")
    cluster_options(p, local=False)
    p.set_defaults(func=serve)


def serve(args: argparse.Namespace) -> int:
    from contextlib import nullcontext

    from workflows.campaigns.cluster import check_cluster, dask_client
    from workflows.campaigns.config import load_campaign
    from workflows.campaigns.directory import resolve_vehicle
    from workflows.interfaces.umbridge_server import serve as run

    config, base = load_campaign(args.config)
    config = config.bound(resolve_vehicle(config, base))  # bad input: exit 2 here
    options = cluster_kwargs(args)
    external = check_cluster(**options) is not None
    with dask_client(**options) if external else nullcontext() as client:
        run(config, host=args.host, port=args.port, client=client,
            ready=lambda url: print(f"serving model 'onset' on {url} (UM-Bridge); "
                                    f"SIGTERM or Ctrl-C stops", flush=True))
    print("stopped", file=sys.stderr)
    return 0
