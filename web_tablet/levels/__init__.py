"""The bundled Science Birds levels of the slingshot task (data; `order.txt` gives the default order)."""
