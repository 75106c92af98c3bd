"""lcom's built-in plugins (installed as the import package ``lcom_plugins``).

Each subpackage registers its components through the ``lcom`` entry-point
group, exactly as a third-party plugin would.
"""
