"""The browser-test harness itself: a widget clicked in real JupyterLab reaches the kernel."""
import pytest

pytestmark = [pytest.mark.browser, pytest.mark.slow]


def test_widget_click_runs_the_callback_in_the_kernel(jupyterlab):
    path = jupyterlab.write_notebook("scratch/harness.ipynb", [
        "import ipywidgets as w, breathless_kit, os\n"
        "out = w.Output()\n"
        "clicks = []\n"
        "def on_click(_):\n"
        "    clicks.append(1)\n"
        "    with out:\n"
        "        print(f'clicked {len(clicks)} times')\n"
        "b = w.Button(description='press me')\n"
        "b.on_click(on_click)\n"
        "display(w.VBox([b, out]))",
        "print('kit from', os.path.dirname(breathless_kit.__file__).endswith('breathless_kit'), 6 * 7)",
    ])
    nb = jupyterlab.open(path)
    try:
        nb.run_all()
        nb.wait_idle()
        assert "clicked" not in nb.output_text(0)
        assert "kit from True 42" in nb.wait_for_text(1, "42")
        nb.click_button("press me", 0)
        nb.wait_for_text(0, "clicked 1 times")
        nb.click_button("press me", 0)
        nb.wait_for_text(0, "clicked 2 times")
        assert nb.execution_count(1) == 2
    finally:
        nb.close()


def test_toolbar_interrupt_stops_a_busy_cell(jupyterlab):
    path = jupyterlab.write_notebook("scratch/busy.ipynb", ["import time\ntime.sleep(120)\nprint('woke' + 'n up')"])
    nb = jupyterlab.open(path)
    try:
        nb.run_cell(0)
        nb.wait_running(0)
        nb.interrupt()
        with pytest.raises(AssertionError, match="KeyboardInterrupt"):
            nb.wait_idle(timeout=20)
        assert "woken up" not in nb.output_text(0)
    finally:
        nb.close()
