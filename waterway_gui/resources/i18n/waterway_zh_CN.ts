<?xml version='1.0' encoding='utf-8'?>
<TS version="2.1" language="zh_CN">
<context>
    <name>ChangePane</name>
    <message>
        <location filename="../../gui/panes.py" line="276" />
        <source>before</source>
        <translation>前期</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="276" />
        <source>swipe</source>
        <translation>卷帘</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="277" />
        <source>after</source>
        <translation>后期</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="277" />
        <source>difference</source>
        <translation>差值</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="287" />
        <source>Auto</source>
        <translation>自动</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="297" />
        <source>Apply weights</source>
        <translation>应用权重</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="306" />
        <source>id</source>
        <translation>编号</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="306" />
        <source>area m²</source>
        <translation>面积 m²</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="306" />
        <source>E</source>
        <translation>东坐标</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="306" />
        <source>N</source>
        <translation>北坐标</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="307" />
        <source>mean D</source>
        <translation>平均 D</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="307" />
        <source>review</source>
        <translation>核查</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="314" />
        <source>View</source>
        <translation>视图</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="319" />
        <source>Threshold D</source>
        <translation>阈值 D</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="320" />
        <source>Band weights</source>
        <translation>波段权重</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="321" />
        <source>Changed area</source>
        <translation>变化面积</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="322" />
        <source>Regions</source>
        <translation>变化区域</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="323" />
        <source>Legend</source>
        <translation>图例</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="326" />
        <source>Review</source>
        <translation>核查</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="327" />
        <source>No region selected.</source>
        <translation>未选择区域。</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="328" />
        <source>Previous</source>
        <translation>上一个</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="329" />
        <source>Next</source>
        <translation>下一个</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="331" />
        <source>(unreviewed)</source>
        <translation>（未核查）</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="337" />
        <source>comment</source>
        <translation>备注</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="338" />
        <source>Save review</source>
        <translation>保存核查</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="339" />
        <source>Draw region</source>
        <translation>手绘区域</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="340" />
        <source>Draw a region the detector missed: click its corners on the map, double-click or Enter to finish, Esc to cancel</source>
        <translation>手绘漏检区域：在地图上依次点击其角点，双击或按回车结束，按 Esc 取消</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="342" />
        <source>Split</source>
        <translation>拆分</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="343" />
        <source>Cut the current region in parts along a line drawn across it</source>
        <translation>沿穿过当前区域绘制的线将其拆分</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="344" />
        <source>Merge selected</source>
        <translation>合并所选</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="345" />
        <source>Merge the regions selected in the table (Ctrl+click) into one</source>
        <translation>将表中所选区域（Ctrl+单击）合并为一个</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="346" />
        <source>Delete</source>
        <translation>删除</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="347" />
        <source>Undo an edit: delete the current drawn, merged or split region</source>
        <translation>撤销编辑：删除当前手绘、合并或拆分的区域</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="356" />
        <source>Class</source>
        <translation>类别</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="357" />
        <source>Severity (1-3)</source>
        <translation>严重程度 (1-3)</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="358" />
        <source>Comment</source>
        <translation>备注</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="381" />
        <source>erosion</source>
        <translation>冲刷侵蚀</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="381" />
        <source>scour</source>
        <translation>淘刷</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="381" />
        <source>deposition</source>
        <translation>淤积</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="382" />
        <source>rockfall / collapse</source>
        <translation>落石 / 坍塌</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="383" />
        <source>revetment or dike damage</source>
        <translation>护岸或丁坝损毁</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="384" />
        <source>vegetation</source>
        <translation>植被</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="384" />
        <source>water-level effect</source>
        <translation>水位影响</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="385" />
        <source>false alarm</source>
        <translation>误报</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="385" />
        <source>other</source>
        <translation>其他</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="425" />
        <source>{0:,.1f} m² ({1:.2f} % of the common coverage)</source>
        <translation>{0:,.1f} m²（占共同覆盖区的 {1:.2f} %）</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="436" />
        <source>D above the threshold, light yellow to deep red:</source>
        <translation>高于阈值的 D，由浅黄到深红：</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="442" />
        <source>drawn</source>
        <translation>手绘</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="442" />
        <source>merged</source>
        <translation>合并</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="442" />
        <source>split</source>
        <translation>拆分</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="464" />
        <source>Drawing a region: {0} point(s). Click the corners on the map; double-click or Enter to finish, Backspace to undo, Esc to cancel.</source>
        <translation>正在绘制区域：{0} 个点。在地图上点击角点；双击或按回车结束，退格键撤销，Esc 取消。</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="468" />
        <source>Cut line: {0} point(s). Click across the region; double-click or Enter to cut, Esc to cancel.</source>
        <translation>拆分线：{0} 个点。在区域上横穿点击；双击或按回车拆分，Esc 取消。</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="1" />
        <source>IR-MAD (robust to lighting)</source>
        <translation>IR-MAD（不受光照影响）</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="1" />
        <source>Difference (paper)</source>
        <translation>差分法（论文）</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="1" />
        <source>Ignore moved shadows</source>
        <translation>忽略移动的阴影</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="1" />
        <source>Ignore vegetation</source>
        <translation>忽略植被</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="1" />
        <source>Detect again</source>
        <translation>重新检测</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="1" />
        <source>Change method</source>
        <translation>变化检测方法</translation>
    </message>
</context>
<context>
    <name>FlightPathPane</name>
    <message>
        <location filename="../../gui/panes.py" line="113" />
        <source>Easting (m)</source>
        <translation>东坐标 (m)</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="114" />
        <source>Northing (m)</source>
        <translation>北坐标 (m)</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="117" />
        <source>before</source>
        <translation>前期</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="118" />
        <source>after</source>
        <translation>后期</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="122" />
        <source>Epoch</source>
        <translation>时相</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="141" />
        <source>raw POS</source>
        <translation>原始 POS</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="148" />
        <source>refined POS</source>
        <translation>优化后 POS</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="163" />
        <source>check: disagrees</source>
        <translation>检查：不一致</translation>
    </message>
</context>
<context>
    <name>LayersPane</name>
    <message>
        <location filename="../../gui/panes.py" line="48" />
        <location filename="../../gui/panes.py" line="96" />
        <source>Change map</source>
        <translation>变化图</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="48" />
        <location filename="../../gui/panes.py" line="96" />
        <source>Footprints</source>
        <translation>像片覆盖范围</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="48" />
        <location filename="../../gui/panes.py" line="96" />
        <source>DOMs (before/after)</source>
        <translation>正射影像（前/后）</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="57" />
        <source>Up</source>
        <translation>上移</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="57" />
        <source>Down</source>
        <translation>下移</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="61" />
        <source>Opacity</source>
        <translation>不透明度</translation>
    </message>
</context>
<context>
    <name>MainWindow</name>
    <message>
        <location filename="../../gui/main_window.py" line="105" />
        <source>Waterway Inspector</source>
        <translation>航道巡检 Waterway Inspector</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="127" />
        <source>Layers</source>
        <translation>图层</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="128" />
        <source>Flight path</source>
        <translation>航线</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="129" />
        <source>Change</source>
        <translation>变化</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="130" />
        <source>EKF residuals</source>
        <translation>EKF 残差</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="131" />
        <source>Log</source>
        <translation>日志</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="169" />
        <source>E — N —</source>
        <translation>东 — 北 —</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="171" />
        <source>GSD —</source>
        <translation>地面分辨率 —</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="192" />
        <source>&amp;File</source>
        <translation>文件(&amp;F)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="193" />
        <source>&amp;New project</source>
        <translation>新建项目(&amp;N)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="194" />
        <source>&amp;Open project…</source>
        <translation>打开项目(&amp;O)…</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="195" />
        <source>&amp;Save project</source>
        <translation>保存项目(&amp;S)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="197" />
        <source>Add &amp;before survey…</source>
        <translation>添加前期航测(&amp;B)…</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="198" />
        <source>Add &amp;after survey…</source>
        <translation>添加后期航测(&amp;A)…</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="199" />
        <source>Open &amp;run folder…</source>
        <translation>打开运行目录(&amp;R)…</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="201" />
        <source>Export PDF &amp;report…</source>
        <translation>导出 PDF 报告(&amp;R)…</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="202" />
        <source>Export change &amp;polygons / GeoTIFF…</source>
        <translation>导出变化多边形 / GeoTIFF(&amp;P)…</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="203" />
        <source>Recent projects</source>
        <translation>最近的项目</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="206" />
        <source>&amp;Quit</source>
        <translation>退出(&amp;Q)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="207" />
        <source>&amp;Process</source>
        <translation>处理(&amp;P)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="208" />
        <source>&amp;Refine POS</source>
        <translation>优化 POS(&amp;R)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="209" />
        <source>Build &amp;DOMs</source>
        <translation>生成正射影像(&amp;D)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="210" />
        <source>Detect &amp;changes</source>
        <translation>变化检测(&amp;C)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="211" />
        <source>Run &amp;all</source>
        <translation>全部运行(&amp;A)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="212" />
        <source>&amp;Cancel</source>
        <translation>取消(&amp;C)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="214" />
        <source>Output C&amp;RS...</source>
        <translation>输出坐标系(&amp;R)...</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="215" />
        <source>&amp;View</source>
        <translation>视图(&amp;V)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="218" />
        <source>&amp;Help</source>
        <translation>帮助(&amp;H)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="219" />
        <source>&amp;About</source>
        <translation>关于(&amp;A)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="220" />
        <source>&amp;Keyboard shortcuts</source>
        <translation>快捷键(&amp;K)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="221" />
        <source>Main</source>
        <translation>主工具栏</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="257" />
        <source>Open project</source>
        <translation>打开项目</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="257" />
        <location filename="../../gui/main_window.py" line="285" />
        <source>Projects (*.wwi)</source>
        <translation>项目文件 (*.wwi)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="262" />
        <source>Open run folder</source>
        <translation>打开运行目录</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="284" />
        <source>Save project</source>
        <translation>保存项目</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="294" />
        <source>cannot save the project: {0}</source>
        <translation>无法保存项目：{0}</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="308" />
        <source>Image folder of the {0} survey</source>
        <translation>{0}航测的影像目录</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="323" />
        <source>A task is already running.</source>
        <translation>已有任务在运行。</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="336" />
        <source>{0}: done</source>
        <translation>{0}：完成</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="344" />
        <source>{0}: failed</source>
        <translation>{0}：失败</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="350" />
        <source>{0}: cancelled</source>
        <translation>{0}：已取消</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="372" />
        <source>Add the before and the after survey first (File menu).</source>
        <translation>请先添加前期和后期航测（文件菜单）。</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="382" />
        <source>UTM zone of the survey (WGS 84, automatic)</source>
        <translation>测区所在 UTM 带（WGS 84，自动）</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="383" />
        <source>CGCS2000 geographic, EPSG:4490 (computed in its Gauss-Krüger zone)</source>
        <translation>CGCS2000 地理坐标，EPSG:4490（在对应高斯-克吕格带中计算）</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="385" />
        <source>EPSG:{0}, CGCS2000 3-degree Gauss-Krüger, central meridian {1}° E</source>
        <translation>EPSG:{0}，CGCS2000 3 度带高斯-克吕格，中央经线 {1}° E</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="397" />
        <source>Output CRS</source>
        <translation>输出坐标系</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="398" />
        <source>DOMs, change rasters and polygons are written in:</source>
        <translation>正射影像、变化栅格和多边形的输出坐标系：</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="426" />
        <source>GSD {0:.3f} m</source>
        <translation>地面分辨率 {0:.3f} m</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="556" />
        <source>Region {0} of {1} (id {2}, {3:.1f} m²)</source>
        <translation>第 {0} / {1} 个区域（编号 {2}，{3:.1f} m²）</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="575" />
        <source>Could not save the review: {0}</source>
        <translation>无法保存审核结果：{0}</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="601" />
        <source>Choose the region to split first (Next/Previous or the table).</source>
        <translation>请先选择要拆分的区域（上一个/下一个或在表中选择）。</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="645" />
        <source>Only regions drawn, merged or split by the inspector can be deleted; mark a detected region as a false alarm instead.</source>
        <translation>只能删除巡检人员手绘、合并或拆分的区域；检测到的区域请标记为误报。</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="701" />
        <source>E {0:,.1f}  N {1:,.1f}</source>
        <translation>东 {0:,.1f}  北 {1:,.1f}</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="711" />
        <location filename="../../gui/main_window.py" line="732" />
        <source>Open a run with a change map first.</source>
        <translation>请先打开含有变化图的运行目录。</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="713" />
        <source>Export change polygons and rasters to</source>
        <translation>导出变化多边形和栅格到</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="734" />
        <source>Export PDF report</source>
        <translation>导出 PDF 报告</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="748" />
        <source>&lt;b&gt;Waterway Inspector {0}&lt;/b&gt;&lt;br&gt;EKF POS refinement, orthophoto mosaics and multi-band difference change detection for low-overlap UAV river surveys.</source>
        <translation>&lt;b&gt;航道巡检 {0}&lt;/b&gt;&lt;br&gt;基于扩展卡尔曼滤波的 POS 优化、正射影像拼接与多波段差分变化检测，适用于低重叠度无人机河道航测。</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="753" />
        <source>F5 refine POS · F6 build DOMs · F7 detect changes · F9 run all · Esc cancel&lt;br&gt;Ctrl+O open · Ctrl+S save · Ctrl+P PDF report · Ctrl+E export changes&lt;br&gt;Swipe view: drag the divider, ← / → nudge it (Shift: ten times further)</source>
        <translation>F5 优化 POS · F6 生成正射影像 · F7 变化检测 · F9 全部运行 · Esc 取消&lt;br&gt;Ctrl+O 打开 · Ctrl+S 保存 · Ctrl+P PDF 报告 · Ctrl+E 导出变化&lt;br&gt;卷帘视图：拖动分隔线，← / → 微调（Shift：十倍步长）</translation>
    </message>
</context>
<context>
    <name>MapView</name>
    <message>
        <location filename="../../gui/mapview.py" line="54" />
        <source>Easting (m)</source>
        <translation>东坐标 (m)</translation>
    </message>
    <message>
        <location filename="../../gui/mapview.py" line="55" />
        <source>Northing (m)</source>
        <translation>北坐标 (m)</translation>
    </message>
</context>
<context>
    <name>ProgressWidget</name>
    <message>
        <location filename="../../gui/main_window.py" line="63" />
        <source>Ready</source>
        <translation>就绪</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="67" />
        <location filename="../../gui/main_window.py" line="84" />
        <location filename="../../gui/main_window.py" line="90" />
        <source>Cancel</source>
        <translation>取消</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="77" />
        <source>Cancelling…</source>
        <translation>正在取消…</translation>
    </message>
</context>
<context>
    <name>ResidualPane</name>
    <message>
        <location filename="../../gui/panes.py" line="187" />
        <source>innovation (px)</source>
        <translation>新息 (像素)</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="189" />
        <source>NIS / dof</source>
        <translation>NIS / 自由度</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="190" />
        <source>exposure</source>
        <translation>曝光点</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="192" />
        <source>Select an exposure in the flight path.</source>
        <translation>请在航线中选择一个曝光点。</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="243" />
        <source>{0} #{1} {2}: innovation {3:.2f} px, NIS {4:.2f} (bound {5:.2f}), ties {6:.0f} used / {7:.0f} rejected, correction dE {8:+.2f} m dN {9:+.2f} m dyaw {10:+.2f}°</source>
        <translation>{0} #{1} {2}：新息 {3:.2f} 像素，NIS {4:.2f}（界限 {5:.2f}），连接点 使用 {6:.0f} / 剔除 {7:.0f}，改正 dE {8:+.2f} m dN {9:+.2f} m d偏航 {10:+.2f}°</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="255" />
        <source>agrees with its neighbours</source>
        <translation>与相邻影像一致</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="255" />
        <source>DISAGREES with its neighbours</source>
        <translation>与相邻影像不一致</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="256" />
        <source>no check point with a neighbour</source>
        <translation>与相邻影像无检查点</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="257" />
        <source>n/a</source>
        <translation>无</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="258" />
        <source>; check points {0}: {1}</source>
        <translation>；检查点 {0}：{1}</translation>
    </message>
</context>
</TS>