"""``pipeline model``: tables of the analytical runup models and their fit to a campaign's results.

Thin, like every command of :mod:`pipeline.cli`: parses arguments, calls :mod:`pipeline.analytical`,
prints and sets the exit code (0 all good, 1 the results cannot be used, 2 usage error; README,
Commands).
:func:`register` adds the ``model`` command to the ``pipeline`` parser.
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from pipeline.cli.common import (
    EXIT_OK,
    EXIT_RUN_FAILED,
    EXIT_USAGE,
    MISSING,
    existing_dir,
    format_table,
    no_subcommand,
    non_negative,
    positive,
    value_list,
)

#: Most rows a ``model runup`` table may have (the product of the value lists).
MAX_TABLE_ROWS = 1_000_000


def register(subparsers) -> argparse.ArgumentParser:
    """Add ``model`` with its subcommands ``runup`` and ``fit`` to the ``pipeline`` parser.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        What ``parser.add_subparsers(...)`` returned in :func:`pipeline.cli.build_parser`.

    Returns
    -------
    argparse.ArgumentParser
        The ``model`` parser.
    """
    model = subparsers.add_parser(
        "model",
        help="analytical runup models (eq. 5 and comparison models): tables, fit to results",
        description="Analytical models of the runup against check and slit dams: the momentum "
        "approach of the reference paper (eq. 5), the point-mass energy runup and the hydraulic "
        "jump, and the hydrodynamic + hydrostatic load model. `runup` tabulates them; `fit` "
        "calibrates alpha_u on OUT/results.csv and writes OUT/comparison.csv.",
    )
    model.set_defaults(handler=lambda args: no_subcommand(model))
    sub = model.add_subparsers(dest="model_command", metavar="SUBCOMMAND", parser_class=type(model))

    runup = sub.add_parser(
        "runup",
        help="table of H = h1/h0 from eq. 5 and the comparison models",
        description="Tabulate, for every combination of the values given, the depth ratio "
        "H = h1/h0 behind the upstream shock from the momentum approach (reference paper, eq. 5), "
        "the shock speed s/u0, the point-mass runup 1 + Fr^2/2, the hydraulic jump "
        "(sqrt(1 + 8 Fr^2/k) - 1)/2 and the Froude limit above which no shock travels upstream. "
        "Each option takes a value, a comma list (1,2,4) or an inclusive range start:stop:step "
        f"(0.5:8:0.5), or a comma list of both. In the table '{MISSING}' means no upstream shock (eq. 5 has no "
        "admissible solution); in the CSV it is an empty field.",
    )
    runup.add_argument("--froude", type=value_list("froude", 0.0), required=True, metavar="VALUES",
                       help="approach Froude number(s) Fr = u0/sqrt(g h0), >= 0")
    runup.add_argument("--B", type=value_list("B", 0.0, 1.0), required=True, metavar="VALUES",
                       help="open fraction(s) B = n_slits b / w in [0, 1] (0: check dam)")
    runup.add_argument("--alpha-u", type=value_list("alpha-u", 0.0), required=True, metavar="VALUES",
                       help="outflow velocity ratio(s) alpha_u = u2/u0 through the slits, >= 0")
    runup.add_argument("--k", type=value_list("k", 0.0, low_open=True), default=[1.0], metavar="VALUES",
                       help="earth-pressure coefficient(s), > 0 (default 1)")
    runup.add_argument("--density-ratio", type=value_list("density-ratio", 0.0, low_open=True),
                       default=[1.0], metavar="VALUES",
                       help="rho1/rho0, density behind the shock over the approach density (default 1)")
    runup.add_argument("--csv", action="store_true", help="print CSV instead of an aligned table")
    runup.set_defaults(handler=cmd_model_runup)

    fit = sub.add_parser(
        "fit",
        help="fit alpha_u on OUT/results.csv, write OUT/comparison.csv",
        description="Fit the outflow ratio alpha_u of eq. 5 (and with --fit-k the earth-pressure "
        "coefficient k) by least squares to the measured shock-depth ratios h1/h0 "
        "(results.csv column shock_depth_ratio) of the runs that have froude, B and that ratio; "
        "print the estimate with its 95 % confidence interval and the maximum relative deviation "
        "of the model from the data; write OUT/comparison.csv: per run the measured shock-depth "
        "ratio vs eq. 5 and the hydraulic jump, the face runup ratio vs the point-mass runup, "
        "and alpha2 vs the load model (alpha = the run's alpha1), with relative deviations. "
        "Eq. 5's h1 is the depth behind the reflected shock, not the runup at the face: each "
        "model is compared with the quantity it predicts.",
    )
    fit.add_argument("out", type=Path, metavar="OUT", help="output folder holding results.csv")
    fit.add_argument("--campaign", type=existing_dir, default=None, metavar="CAMPAIGN",
                     help="take k, rho1/rho0 and fit_k from CAMPAIGN/campaign.toml [model] "
                     "(as `pipeline run` does); the options below win")
    fit.add_argument("--k", type=positive, default=None, metavar="VALUE",
                     help="earth-pressure coefficient of every model (start value with --fit-k; "
                     "default: the campaign's, else 1)")
    fit.add_argument("--fit-k", action="store_true", default=None, help="fit k as well as alpha_u")
    fit.add_argument("--density-ratio", type=positive, default=None, metavar="VALUE",
                     help="rho1/rho0 for eq. 5 (default: the campaign's, else 1)")
    fit.add_argument("--alpha-u", type=non_negative, default=None, metavar="VALUE",
                     help="do not fit: use this alpha_u for comparison.csv")
    fit.set_defaults(handler=cmd_model_fit)
    return model


def cmd_model_runup(args) -> int:
    """Handler of ``pipeline model runup`` (returns the exit code)."""
    from pipeline.analytical.tables import runup_table

    rows = math.prod(len(v) for v in (args.froude, args.B, args.alpha_u, args.k, args.density_ratio))
    if rows > MAX_TABLE_ROWS:
        print(f"pipeline model runup: the table would have {rows} rows (at most {MAX_TABLE_ROWS})",
              file=sys.stderr)
        return EXIT_USAGE
    table = runup_table(args.froude, args.B, args.alpha_u, args.k, args.density_ratio)
    if args.csv:
        sys.stdout.write(table.to_csv(index=False, na_rep="", float_format="%.10g"))
    else:
        print(format_table(table, digits=5))
        if table["H_momentum"].isna().any():
            print(f"{MISSING}: no upstream shock: eq. 5 has no root with A > 1 and A B alpha_u < 1 "
                  "(Fr above froude_limit; froude_limit 0: at no Fr; for alpha_u > 1 also below a "
                  "lower bound)")
    return EXIT_OK


def cmd_model_fit(args) -> int:
    """Handler of ``pipeline model fit`` (returns the exit code)."""
    import dataclasses

    from pipeline.analytical.campaign_fit import (
        ModelSettings,
        campaign_model_settings,
        fit_campaign,
    )
    from pipeline.errors import InputError

    try:
        settings = campaign_model_settings(args.campaign) if args.campaign else ModelSettings()
        given = {name: value for name, value in (("earth_pressure_k", args.k), ("density_ratio", args.density_ratio),
                                                 ("fit_k", args.fit_k)) if value is not None}
        if given:
            settings = dataclasses.replace(settings, **given, source="the command line" if not args.campaign
                                           else f"{settings.source} and the command line")
        result = fit_campaign(args.out, settings, alpha_u=args.alpha_u)
    except InputError as exc:
        print(f"pipeline model fit: {exc}", file=sys.stderr)
        return EXIT_RUN_FAILED
    for line in result.lines:
        print(line)
    print(f"wrote {result.path} ({result.n_runs} runs)" if result.written
          else f"{result.path}: unchanged ({result.n_runs} runs)")
    return EXIT_OK
