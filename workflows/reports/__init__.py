"""What a reviewer reads: the reliability report of a campaign (``campaign_report``),
its flight-control page (``control_report``) and calibration section
(``calibration_report``), the page rendering (``page``, ``templates/``), the figures
(``plots``), and the demo (``demo``: campaign, surrogate and report, the main job).

A report imports studies and campaigns, never an interface or the CLI.
"""
