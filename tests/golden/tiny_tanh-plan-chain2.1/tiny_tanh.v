// golden case tiny_tanh-plan-chain2.1
// Model tiny_tanh (hash 33db28c2186c470f), target xc7z020clg400-1, scheduled for 200 MHz.
// LATENCY = 12 cycles, II = 8 cycle(s): a vector taken at cycle t (in_valid && in_ready)
// appears at t + LATENCY with out_valid high; a new vector can be taken every II cycles.
// in_data: 2 x Q6.3 (6 bits each, element 0 in the least significant bits).
// out_data: 1 x Q10.6 (10 bits each, element 0 in the least significant bits).
`timescale 1ns / 1ps
`default_nettype none
module tiny_tanh (
    input  wire                  clk,
    input  wire                  rst,
    input  wire                  in_valid,
    output wire                  in_ready,
    input  wire [11:0] in_data,
    output reg                   out_valid,
    output wire [9:0] out_data
);
    // ---- valid pipe: tap k is high k cycles after a vector was taken ----
    wire n_accept = in_valid & in_ready;
    reg [11:1] n_vp;
    reg [2:0] n_ph1_8;
    always @(posedge clk) begin
        if (rst) n_vp <= 11'd0;
        else n_vp <= {n_vp[10:1], n_accept};
    end
    always @(posedge clk)
        if (rst) n_ph1_8 <= 3'd0;
        else if (n_vp[1]) n_ph1_8 <= 3'd1;
        else if (n_ph1_8 == 3'd0 || n_ph1_8 == 3'd7) n_ph1_8 <= 3'd0;
        else n_ph1_8 <= n_ph1_8 + 3'd1;
    assign in_ready = ~rst & ~(|n_vp[7:1]);
    always @(posedge clk) begin
        if (rst) out_valid <= 1'b0;
        else out_valid <= n_vp[11];
    end

    // ---- datapath ----
    wire signed [5:0] n0_in0 = in_data[5:0];
    reg signed [5:0] n1_in0_q;
    always @(posedge clk) if (rst) n1_in0_q <= 6'd0; else if (n_accept) n1_in0_q <= n0_in0;
    wire signed [5:0] n2_in1 = in_data[11:6];
    reg signed [5:0] n3_in1_q;
    always @(posedge clk) if (rst) n3_in1_q <= 6'd0; else if (n_accept) n3_in1_q <= n2_in1;
    wire [2:0] n4_fc1_phase = n_ph1_8;
    wire signed [7:0] n5_fc1_fc2_d0_xm = ({8{(n_vp[1] | n_vp[3])}} & {{2{n1_in0_q[5]}}, n1_in0_q}) | ({8{n_vp[2]}} & {{2{n3_in1_q[5]}}, n3_in1_q}) | ({8{n_vp[7]}} & n46_fc1_tanh_y0) | ({8{n_vp[8]}} & n45_fc1_tanh_l0_rom);
    reg signed [7:0] n6_fc1_fc2_d0_xr;
    always @(posedge clk) if (rst) n6_fc1_fc2_d0_xr <= 8'd0; else n6_fc1_fc2_d0_xr <= n5_fc1_fc2_d0_xm;
    wire signed [5:0] n7_fc1_fc2_d0_wr;
    tiny_tanh_rom0 u_n7_fc1_fc2_d0_wr (.clk(clk), .en(1'b1), .addr(n4_fc1_phase), .q(n7_fc1_fc2_d0_wr));
    wire signed [12:0] n8_fc1_fc2_d0_m = $signed({{5{n6_fc1_fc2_d0_xr[7]}}, n6_fc1_fc2_d0_xr}) * $signed({{7{n7_fc1_fc2_d0_wr[5]}}, n7_fc1_fc2_d0_wr});
    wire signed [0:0] n9_fc1_fc2_d0_b0_0 = $signed(1'h0);
    wire signed [5:0] n10_fc1_fc2_d0_b0_1 = $signed(6'h10);
    wire signed [10:0] n11_fc1_fc2_d0_b1_0 = $signed(11'h200);
    wire [0:0] n12_fc1_fc2_d0_one = 1'h1;
    wire [0:0] n13_fc1_fc2_d0_startm = ({1{(n_vp[1] | n_vp[3] | n_vp[7])}} & n12_fc1_fc2_d0_one);
    reg [0:0] n14_fc1_fc2_d0_start;
    always @(posedge clk) if (rst) n14_fc1_fc2_d0_start <= 1'd0; else n14_fc1_fc2_d0_start <= $signed(n13_fc1_fc2_d0_startm);
    wire signed [10:0] n15_fc1_fc2_d0_biasm = ({11{n_vp[1]}} & {{10{n9_fc1_fc2_d0_b0_0[0]}}, n9_fc1_fc2_d0_b0_0}) | ({11{n_vp[3]}} & {{5{n10_fc1_fc2_d0_b0_1[5]}}, n10_fc1_fc2_d0_b0_1}) | ({11{n_vp[7]}} & n11_fc1_fc2_d0_b1_0);
    reg signed [10:0] n16_fc1_fc2_d0_bias;
    always @(posedge clk) if (rst) n16_fc1_fc2_d0_bias <= 11'd0; else n16_fc1_fc2_d0_bias <= n15_fc1_fc2_d0_biasm;
    wire signed [13:0] n17_fc1_fc2_d0_fb = n14_fc1_fc2_d0_start ? {{3{n16_fc1_fc2_d0_bias[10]}}, n16_fc1_fc2_d0_bias} : n19_fc1_fc2_d0_acc;
    wire signed [13:0] n18_fc1_fc2_d0_s = $signed({{1{n8_fc1_fc2_d0_m[12]}}, n8_fc1_fc2_d0_m}) + n17_fc1_fc2_d0_fb;
    reg signed [13:0] n19_fc1_fc2_d0_acc;
    always @(posedge clk) if (rst) n19_fc1_fc2_d0_acc <= 14'd0; else n19_fc1_fc2_d0_acc <= n18_fc1_fc2_d0_s;
    wire signed [13:0] n20_fc1_fc2_d0_r1_q = n19_fc1_fc2_d0_acc;
    wire signed [10:0] n20_fc1_fc2_d0_r1 = n20_fc1_fc2_d0_r1_q[10:0];
    wire n20_fc1_fc2_d0_r1_q_unused = &{1'b0, n20_fc1_fc2_d0_r1_q[13:11]};
    wire signed [13:0] n21_fc1_fc2_d0_r2_x = n19_fc1_fc2_d0_acc;
    wire signed [6:0] n21_fc1_fc2_d0_r2_q = $signed(n21_fc1_fc2_d0_r2_x[13:7]);
    wire n21_fc1_fc2_d0_r2_x_unused = &{1'b0, n21_fc1_fc2_d0_r2_x[6:0]};
    wire signed [9:0] n21_fc1_fc2_d0_r2 = $signed({{3{n21_fc1_fc2_d0_r2_q[6]}}, n21_fc1_fc2_d0_r2_q});
    wire signed [7:0] n22_fc1_fc2_d1_xm = ({8{(n_vp[1] | n_vp[3])}} & {{2{n3_in1_q[5]}}, n3_in1_q}) | ({8{n_vp[2]}} & {{2{n1_in0_q[5]}}, n1_in0_q}) | ({8{n_vp[8]}} & n47_fc1_tanh_y2);
    reg signed [7:0] n23_fc1_fc2_d1_xr;
    always @(posedge clk) if (rst) n23_fc1_fc2_d1_xr <= 8'd0; else n23_fc1_fc2_d1_xr <= n22_fc1_fc2_d1_xm;
    wire signed [6:0] n24_fc1_fc2_d1_wr;
    tiny_tanh_rom1 u_n24_fc1_fc2_d1_wr (.clk(clk), .en(1'b1), .addr(n4_fc1_phase), .q(n24_fc1_fc2_d1_wr));
    wire signed [12:0] n25_fc1_fc2_d1_m = $signed({{5{n23_fc1_fc2_d1_xr[7]}}, n23_fc1_fc2_d1_xr}) * $signed({{6{n24_fc1_fc2_d1_wr[6]}}, n24_fc1_fc2_d1_wr});
    wire signed [6:0] n26_fc1_fc2_d1_b0_2 = $signed(7'h40);
    wire [0:0] n27_fc1_fc2_d1_startm = ({1{(n_vp[1] | n_vp[2] | n_vp[8])}} & n12_fc1_fc2_d0_one);
    reg [0:0] n28_fc1_fc2_d1_start;
    always @(posedge clk) if (rst) n28_fc1_fc2_d1_start <= 1'd0; else n28_fc1_fc2_d1_start <= $signed(n27_fc1_fc2_d1_startm);
    wire signed [6:0] n29_fc1_fc2_d1_biasm = ({7{(n_vp[1] | n_vp[8])}} & {{6{n9_fc1_fc2_d0_b0_0[0]}}, n9_fc1_fc2_d0_b0_0}) | ({7{n_vp[2]}} & n26_fc1_fc2_d1_b0_2);
    reg signed [6:0] n30_fc1_fc2_d1_bias;
    always @(posedge clk) if (rst) n30_fc1_fc2_d1_bias <= 7'd0; else n30_fc1_fc2_d1_bias <= n29_fc1_fc2_d1_biasm;
    wire signed [13:0] n31_fc1_fc2_d1_fb = n28_fc1_fc2_d1_start ? {{7{n30_fc1_fc2_d1_bias[6]}}, n30_fc1_fc2_d1_bias} : n33_fc1_fc2_d1_acc;
    wire signed [13:0] n32_fc1_fc2_d1_s = $signed({{1{n25_fc1_fc2_d1_m[12]}}, n25_fc1_fc2_d1_m}) + n31_fc1_fc2_d1_fb;
    reg signed [13:0] n33_fc1_fc2_d1_acc;
    always @(posedge clk) if (rst) n33_fc1_fc2_d1_acc <= 14'd0; else n33_fc1_fc2_d1_acc <= n32_fc1_fc2_d1_s;
    wire signed [13:0] n34_fc1_fc2_d1_r1_q = n33_fc1_fc2_d1_acc;
    wire signed [10:0] n34_fc1_fc2_d1_r1 = n34_fc1_fc2_d1_r1_q[10:0];
    wire n34_fc1_fc2_d1_r1_q_unused = &{1'b0, n34_fc1_fc2_d1_r1_q[13:11]};
    wire signed [13:0] n35_fc1_fc2_d1_r2_x = n33_fc1_fc2_d1_acc;
    wire signed [6:0] n35_fc1_fc2_d1_r2_q = $signed(n35_fc1_fc2_d1_r2_x[13:7]);
    wire n35_fc1_fc2_d1_r2_x_unused = &{1'b0, n35_fc1_fc2_d1_r2_x[6:0]};
    wire signed [9:0] n35_fc1_fc2_d1_r2 = $signed({{3{n35_fc1_fc2_d1_r2_q[6]}}, n35_fc1_fc2_d1_r2_q});
    reg signed [10:0] n36_fc1_y0;
    always @(posedge clk) if (rst) n36_fc1_y0 <= 11'd0; else if (n_vp[4]) n36_fc1_y0 <= n20_fc1_fc2_d0_r1;
    reg signed [13:0] n37_fc1_u1_ps0;
    always @(posedge clk) if (rst) n37_fc1_u1_ps0 <= 14'd0; else if (n_vp[5]) n37_fc1_u1_ps0 <= n19_fc1_fc2_d0_acc;
    reg signed [13:0] n38_fc1_u1_ps1;
    always @(posedge clk) if (rst) n38_fc1_u1_ps1 <= 14'd0; else if (n_vp[3]) n38_fc1_u1_ps1 <= n33_fc1_fc2_d1_acc;
    wire [10:0] n39_fc1_u1_sum_h;
    tiny_tanh_add #(.W(11), .SUB(0)) u_n39_fc1_u1_sum (.a(n37_fc1_u1_ps0[10:0]), .b(n38_fc1_u1_ps1[10:0]), .s(n39_fc1_u1_sum_h));
    wire signed [10:0] n39_fc1_u1_sum = n39_fc1_u1_sum_h;
    wire signed [10:0] n40_fc1_u1_r_q = n39_fc1_u1_sum;
    wire signed [10:0] n40_fc1_u1_r = n40_fc1_u1_r_q[10:0];
    reg signed [10:0] n41_fc1_y1;
    always @(posedge clk) if (rst) n41_fc1_y1 <= 11'd0; else if (n_vp[6]) n41_fc1_y1 <= n40_fc1_u1_r;
    reg signed [10:0] n42_fc1_y2;
    always @(posedge clk) if (rst) n42_fc1_y2 <= 11'd0; else if (n_vp[5]) n42_fc1_y2 <= n34_fc1_fc2_d1_r1;
    wire signed [10:0] n43_fc1_tanh_l0_xm = ({11{n_vp[5]}} & n36_fc1_y0) | ({11{n_vp[6]}} & n42_fc1_y2) | ({11{n_vp[7]}} & n41_fc1_y1);
    wire signed [10:0] n44_fc1_tanh_ix_x = n43_fc1_tanh_l0_xm;
    wire signed [11:0] n44_fc1_tanh_ix_s = $signed({n44_fc1_tanh_ix_x[10], n44_fc1_tanh_ix_x}) + $signed({8'd0, {4{n44_fc1_tanh_ix_x[10]}}});
    wire signed [7:0] n44_fc1_tanh_ix_t = n44_fc1_tanh_ix_s[11:4];
    wire n44_fc1_tanh_ix_s_unused = &{1'b0, n44_fc1_tanh_ix_s[3:0]};
    wire signed [8:0] n44_fc1_tanh_ix_w = $signed({{1{n44_fc1_tanh_ix_t[7]}}, n44_fc1_tanh_ix_t});
    wire signed [8:0] n44_fc1_tanh_ix_i = (n44_fc1_tanh_ix_w < $signed(9'h1e0)) ? $signed(9'h0) : (n44_fc1_tanh_ix_w > $signed(9'h1f)) ? $signed(9'h3f) : n44_fc1_tanh_ix_w + $signed(9'h20);
    wire [5:0] n44_fc1_tanh_ix = n44_fc1_tanh_ix_i[5:0];
    wire n44_fc1_tanh_ix_i_unused = &{1'b0, n44_fc1_tanh_ix_i[8:6]};
    wire signed [7:0] n45_fc1_tanh_l0_rom;
    tiny_tanh_rom2 u_n45_fc1_tanh_l0_rom (.clk(clk), .en((n_vp[5] | n_vp[6] | n_vp[7])), .addr(n44_fc1_tanh_ix), .q(n45_fc1_tanh_l0_rom));
    reg signed [7:0] n46_fc1_tanh_y0;
    always @(posedge clk) if (rst) n46_fc1_tanh_y0 <= 8'd0; else if (n_vp[6]) n46_fc1_tanh_y0 <= n45_fc1_tanh_l0_rom;
    reg signed [7:0] n47_fc1_tanh_y2;
    always @(posedge clk) if (rst) n47_fc1_tanh_y2 <= 8'd0; else if (n_vp[7]) n47_fc1_tanh_y2 <= n45_fc1_tanh_l0_rom;
    reg signed [13:0] n48_fc2_u0_ps0;
    always @(posedge clk) if (rst) n48_fc2_u0_ps0 <= 14'd0; else if (n_vp[10]) n48_fc2_u0_ps0 <= n19_fc1_fc2_d0_acc;
    reg signed [13:0] n49_fc2_u0_ps1;
    always @(posedge clk) if (rst) n49_fc2_u0_ps1 <= 14'd0; else if (n_vp[10]) n49_fc2_u0_ps1 <= n33_fc1_fc2_d1_acc;
    wire [13:0] n50_fc2_u0_sum_h;
    tiny_tanh_add #(.W(14), .SUB(0)) u_n50_fc2_u0_sum (.a(n48_fc2_u0_ps0), .b(n49_fc2_u0_ps1), .s(n50_fc2_u0_sum_h));
    wire signed [13:0] n50_fc2_u0_sum = n50_fc2_u0_sum_h;
    wire signed [13:0] n51_fc2_u0_r_x = n50_fc2_u0_sum;
    wire signed [6:0] n51_fc2_u0_r_q = $signed(n51_fc2_u0_r_x[13:7]);
    wire n51_fc2_u0_r_x_unused = &{1'b0, n51_fc2_u0_r_x[6:0]};
    wire signed [9:0] n51_fc2_u0_r = $signed({{3{n51_fc2_u0_r_q[6]}}, n51_fc2_u0_r_q});
    reg signed [9:0] n52_fc2_y0;
    always @(posedge clk) if (n_vp[11]) n52_fc2_y0 <= n51_fc2_u0_r;
    wire n21_fc1_fc2_d0_r2_unused = &{1'b0, n21_fc1_fc2_d0_r2[9], n21_fc1_fc2_d0_r2[8], n21_fc1_fc2_d0_r2[7], n21_fc1_fc2_d0_r2[6], n21_fc1_fc2_d0_r2[5], n21_fc1_fc2_d0_r2[4], n21_fc1_fc2_d0_r2[3], n21_fc1_fc2_d0_r2[2], n21_fc1_fc2_d0_r2[1], n21_fc1_fc2_d0_r2[0]};
    wire n35_fc1_fc2_d1_r2_unused = &{1'b0, n35_fc1_fc2_d1_r2[9], n35_fc1_fc2_d1_r2[8], n35_fc1_fc2_d1_r2[7], n35_fc1_fc2_d1_r2[6], n35_fc1_fc2_d1_r2[5], n35_fc1_fc2_d1_r2[4], n35_fc1_fc2_d1_r2[3], n35_fc1_fc2_d1_r2[2], n35_fc1_fc2_d1_r2[1], n35_fc1_fc2_d1_r2[0]};
    wire n37_fc1_u1_ps0_unused = &{1'b0, n37_fc1_u1_ps0[13], n37_fc1_u1_ps0[12], n37_fc1_u1_ps0[11]};
    wire n38_fc1_u1_ps1_unused = &{1'b0, n38_fc1_u1_ps1[13], n38_fc1_u1_ps1[12], n38_fc1_u1_ps1[11]};

    assign out_data = n52_fc2_y0;
endmodule
`default_nettype wire
