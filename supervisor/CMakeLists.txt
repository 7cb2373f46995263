# Owned by the component's author; lists only files that exist.
