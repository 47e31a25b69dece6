"""Pictures (optional extra ``conebot[viz]``): still views, animations, profiles, maps, HTML.

Nothing below this package imports matplotlib; the command line imports it only when a
picture is asked for.
"""
